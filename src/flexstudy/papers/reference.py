"""Values printed in the two papers, used only as reference columns beside computed ones.

Nothing in this module is ever written as a result of ours: the table builders
put these numbers in ``paper_*`` columns next to the values the pipeline
computes, with the deviation.

* ``single_link_2023``: Quyen et al., single-link flexible manipulator (2023).
* ``tr_2022``: Khang & Dat, rigid-flexible two-link manipulator T-R (2022).
"""

__all__ = ["PAPERS"]

_NAN = None

PAPERS = {
    "single_link_2023": {
        # eq. after Table I
        "modal_constants": {"C": -0.7046317896, "D": -0.4607100845, "m": 0.8998501520,
                            "k_star": 16.95515100, "X_tip": -2.0},
        # Table III: first L9 iteration at Omega = 2 pi, rho_d = 0.3
        "first_iteration": {
            "case": "2pi",
            "rho_max": [4.0561, 1.2233, 1.0570, 0.4767, 0.6879, 0.9062, 0.4802, 0.0181, 0.4158],
            "snr": [-11.4948, 0.6930, 2.4184, 15.0542, 8.2258, 4.3473, 14.8872, 10.9991, 18.7229],
            # text before eq. (50): mean SNR of each level (dB); level 3 of kd1 from eq. (50)
            "level_mean_snr": {"kp1": [-2.79447, 9.2091, 14.86973], "kd1": [6.148867, 6.6393, 8.4962]},
        },
        # Table IV: levels after the first iteration (kd1 level 3 printed 35; the rule gives 35.5)
        "levels_after_first": {"kp1": [15.0, 25.0, 35.0], "kd1": [16.5, 26.0, 35.0]},
        # Table V: best mean SNR per factor, per iteration (rows 1-5 and 56-60 printed)
        "snr_history": {
            "case": "2pi",
            "rows": {
                1: [14.8697, 8.4962, 11.68295, 10.15538],
                2: [23.1742, 20.9025, 22.03835, 1.290155],
                3: [27.3572, 28.9904, 28.1738, 0.666836],
                4: [33.4549, 34.104, 33.77945, 0.105333],
                5: [44.2991, 47.0856, 45.69235, 1.941146],
                56: [274.9553, 274.9553, 274.9553, 0.0],
                57: [274.9553, 274.9553, 274.9553, 0.0],
                58: [274.9553, 274.9553, 274.9553, 0.0],
                59: [274.9553, 274.9553, 274.9553, 0.0],
                60: [274.9553, 274.9553, 274.9553, 0.0],
            },
        },
        # Table VI: designed gains per case
        "gains": {
            "2pi": {"kp1": 37.1617, "kd1": 29.241},
            "4pi": {"kp1": 28.7617, "kd1": 11.7501},
            "6pi": {"kp1": 22.2666, "kd1": 6.7208},
            "8pi": {"kp1": 23.0147, "kd1": 6.8628},
            "10pi": {"kp1": 20.1903, "kd1": 5.4368},
            "12pi": {"kp1": 15.0579, "kd1": 3.7541},
        },
    },
    "tr_2022": {
        # eq. (10)
        "modal_constants": {"C": -0.2348772632, "D": -0.0511900094, "m": 0.2999500508,
                            "k_star": 457.7890772, "X_tip": -1.999847202},
        # Table 2: moduli of the uncontrolled multipliers
        "uncontrolled": {
            "1pi": [1.0, 22.6578, 0.1304, 0.9293, 0.9293, 0.9729],
            "2pi": [1.0, 10.8771, 0.9864, 0.0893, 0.9844, 0.9844],
            "4pi": [1.0, 0.9935, 0.9935, 0.9934, 0.9934, 0.9934],
            "8pi": [1.0, 0.9967, 0.9967, 1.0127, 1.0127, 0.9966],
        },
        # Table 4: first L9 iteration at Omega = pi (the text says rho_d = 0.4; the SNRs fit 0.9)
        "first_iteration": {
            "case": "1pi",
            "rho_max": [0.9797, 0.9607, 0.9934, 0.9995, 0.8180, 0.9798, 0.8405, 0.9887, 0.9473],
            "snr": [21.9716, 24.3338, 20.5969, 20.0417, 21.7272, 21.9636, 24.5169, 21.0389, 26.4990],
        },
        # Table 5: levels after the first iteration
        "levels_after_first": {"kp1": [6.5, 10.0, 13.5], "kp2": [12.6, 25.0, 37.4],
                               "kd1": [2.5, 5.0, 17.5], "kd2": [0.055, 0.1, 17.55]},
        # Table 6: best mean SNR per factor, per iteration (rows 1-5 and 56-60 printed)
        "snr_history": {
            "case": "1pi",
            "rows": {
                1: [5.6523, 5.7342, 6.4098, 5.849, 5.911325, 0.087707237],
                2: [14.3583, 20.3713, 14.634, 14.4645, 15.957025, 6.504942857],
                3: [22.118, 20.6996, 23.6227, 19.0499, 21.37255, 2.866608863],
                4: [30.0972, 35.592, 31.9126, 44.4944, 35.52405, 30.74126709],
                5: [38.3261, 41.7656, 39.2035, 37.4125, 39.176925, 2.634760812],
                56: [137.2585] * 5 + [0.0],
                57: [137.2585] * 5 + [0.0],
                58: [137.2585] * 5 + [0.0],
                59: [137.2585] * 5 + [0.0],
                60: [137.2585] * 5 + [0.0],
            },
        },
        # Table 7: designed gains per case
        "gains": {
            "1pi": {"kp1": 9.0838, "kp2": 0.1057, "kd1": 20.478, "kd2": 0.0026},
            "2pi": {"kp1": 14.8229, "kp2": 0.1296, "kd1": 17.5, "kd2": 0.065},
            "4pi": {"kp1": 11.7505, "kp2": 0.0764, "kd1": 6.1743, "kd2": 0.064},
            "8pi": {"kp1": 7.3226, "kp2": 0.1064, "kd1": 8.0228, "kd2": 0.0604},
            "9pi": {"kp1": 13.8598, "kp2": 0.0507, "kd1": 28.4096, "kd2": 0.0525},
        },
    },
}
