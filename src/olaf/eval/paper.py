"""The paper's hardware numbers that the experiments set their results beside, one dict per
experiment. Here, not in the experiments, so that one experiment can quote another's without
importing it: ``thermal-tradeoff`` runs no policy and plots the ``thermal-reward`` hour, and
importing ``olaf.eval.thermal_reward`` would load the environment.
"""

TRACKING = {"stand": (3.87, 2.40), "walk": (4.02, 2.01)}  # deg, mean +- std, hardware
THERMAL_FIT = {"alpha": 0.038, "beta": 0.377, "T_ambient": 43.94, "validation_mae_C": 1.87}
THERMAL_REWARD = {
    "baseline_reaches_100C_within_s": 40.0,
    "T_max_C": 80.0,
    "hour_final_minute_T_C": 77.3,
    "hour_final_minute_tracking_rad": 0.14,
}
IMPACT = {"sound_drop_dB": 13.5, "minutes": 5.0}
