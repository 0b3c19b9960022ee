"""Optimal control of the kick: the Pinocchio->CasADi bridge (:mod:`kickverify.ocp.bridge`),
the transcription, the kick problems and the solve.

Kept free of imports so that ``import kickverify.ocp.<module>`` loads only what it needs.
"""
