"""The rollout: one compiled ``scan`` over time of the step, batched over variants.

``step`` holds the carry and one physics step; ``batch`` the ``vmap``/``scan`` and the cached
compile; ``tracecache`` the traced programs on disk; ``reference`` the same step in MuJoCo C.
"""

from mjxleg.rollout.batch import TRACE_COUNT, compiled_rollout, run_batch
from mjxleg.rollout.step import (
    SOFT_PEAK_TEMPERATURE,
    Carry,
    finalize,
    initial_carry,
    kinematics,
    make_step,
    next_force_state,
    physics_step,
    run_one,
    variant_model,
)

__all__ = ["SOFT_PEAK_TEMPERATURE", "TRACE_COUNT", "Carry", "compiled_rollout", "finalize", "initial_carry",
           "kinematics", "make_step", "next_force_state", "physics_step", "run_batch", "run_one", "variant_model"]
