# Issue 20 option 3: the ZV input shaper at the cable's first pendulum mode (sim/shaper.py).
shaper: zv
