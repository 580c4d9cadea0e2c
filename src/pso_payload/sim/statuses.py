"""How a flight ended: the status codes the kernel writes and every reader of its results names.

reached: settled at the target (final payload error <= sim.settle_radius); timeout: the horizon
came first (cost=delivery, the default: a failure, penalised in J, but counted apart from the
others and not in FAILURES; cost=time / safe: no failure, no penalty); collision, diverged, stuck,
swing: failures (penalised in J); pruned: stopped as soon as its running J exceeded the bound its
optimiser passed in (J is then a lower bound, never an exact value). A flight's code is its index in STATUS.
"""

STATUS = ("reached", "collision", "diverged", "stuck", "timeout", "swing", "pruned")
REACHED, COLLISION, DIVERGED, STUCK, TIMEOUT, SWING, PRUNED = range(7)
FAILURES = ("collision", "diverged", "stuck", "swing")
