"""Calibration: fit ``Params`` leaves to reference metrics.

``gradient`` is the gradient calibration (forward-mode Jacobian, optax or Gauss-Newton steps, annealed
rupture masks); ``lsq`` the batched least squares (scipy, forward differences from one batched rollout);
``resolve`` checks and resolves their inputs.
"""

from mjxleg.calibration.gradient import (
    BATCH_MODES,
    DEFAULT_OPTIMIZER,
    GAUSS_NEWTON_DAMPING,
    GAUSS_NEWTON_OPTIMIZER,
    LOSSES,
    CalibrationResult,
    LossEval,
    calibrate,
    clear_cache,
    fitted_params,
    loss_and_grad,
    mean_relerr,
    mse_rel,
)

__all__ = ["BATCH_MODES", "DEFAULT_OPTIMIZER", "GAUSS_NEWTON_DAMPING", "GAUSS_NEWTON_OPTIMIZER", "LOSSES",
           "CalibrationResult", "LossEval", "calibrate", "clear_cache", "fitted_params",
           "loss_and_grad", "mean_relerr", "mse_rel"]
