"""Studies: the chain for one spec (:func:`compare_kicks`) and sweeps of it over many specs,
robot parameters and execution errors (:mod:`kickverify.study.sweep`, on Ray).

Kept free of heavy imports: ``kickverify.study.sweep`` imports Ray and pyarrow only when a sweep
runs.
"""

from kickverify.study.compare import KICK_KINDS, KICKS, MODES, compare_kicks, run_chain

__all__ = ["KICK_KINDS", "KICKS", "MODES", "compare_kicks", "run_chain"]
