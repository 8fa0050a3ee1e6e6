"""The rollout: one compiled ``scan`` over time of the step, batched over variants.

``loop`` is the rig-independent machinery (the time loop, the batching and the cached compile), run by every
rig through a ``loop.Rig`` of its functions; ``step`` holds the human limb's carry and physics step (its
``rig``) and ``mjx_step``, the MJX step every rig uses; ``batch`` the human limb's batched rollout and compile
per Scenario; ``tracecache`` the traced programs on disk; ``reference`` the MuJoCo C loop of every rig
(``run_c``) and the human limb's ``simulate_c``.
"""

from mjxleg.rollout.batch import compiled_rollout, run_batch
from mjxleg.rollout.step import (
    SOFT_PEAK_TEMPERATURE,
    Carry,
    base_model,
    finalize,
    initial_carry,
    kinematics,
    make_step,
    mjx_step,
    next_force_state,
    physics_step,
    run_one,
    variant_model,
)

__all__ = ["SOFT_PEAK_TEMPERATURE", "Carry", "base_model", "compiled_rollout", "finalize", "initial_carry",
           "kinematics", "make_step", "mjx_step", "next_force_state", "physics_step", "run_batch", "run_one",
           "variant_model"]
