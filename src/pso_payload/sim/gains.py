"""The six leader gains the optimisers tune (paper §IV): their names, in the order of a gain vector,
and the box every gain lies in."""

GAIN_NAMES = ("k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz")
GAIN_BOUNDS = (0.001, 1.0)
