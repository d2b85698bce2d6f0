"""The paper's published figures (section 5), in one place, to print beside ours.

Each row maps a metric to (mean, sd) as the paper prints them: L (m), N (its "Number of Search
Nodes"), T (s), "1-S" (its "Smoothness" column, which falls as paths get smoother: 1 - S of
Eq. 15), C (turns), A (mean turning angle, deg). Algorithm keys are our planner names.

Where the paper disagrees with itself we quote its tables: its text gives the hybrid outdoors
as 6500.42 m, 40.1 turns and 34.7 deg, its Table 6 6634.80 m, 45 and 40.0 deg. Its Table 7 is
its Tables 5 and 6 added (L 7018.77 = 135.48 + 6883.29 for A*; nodes 12 584 = 643 + 11 941).
"""

from __future__ import annotations

__all__ = ["TABLE5", "TABLE6", "TABLE7", "TABLE8", "TABLE9", "TABLES", "PLANNER_ORDER", "PAPER_NAMES", "SECTION_5_4"]

#: the nine planners in the paper's row order, and what it calls them
PLANNER_ORDER = ("astar", "ga", "rrt_star", "pso", "apf", "hybrid", "aco", "theta_star", "informed_rrt_star")
PAPER_NAMES = {"astar": "Standard A*", "ga": "GA", "rrt_star": "RRT*", "pso": "PSO", "apf": "Basic APF",
               "hybrid": "Hybrid A*-APF", "aco": "ACO", "theta_star": "Theta*", "informed_rrt_star": "Informed RRT*"}

_KEYS = ("L", "N", "T", "1-S", "C", "A")


def _rows(table: dict) -> dict:
    return {alg: dict(zip(_KEYS, cells)) for alg, cells in table.items()}


#: Table 5, the indoor warehouse
TABLE5 = _rows({
    "astar": ((135.48, 0.00), (643, 0), (0.148, 0.054), (0.1444, 0.0), (16.0, 0.0), (45.0, 0.0)),
    "ga": ((163.80, 19.34), (5000, 0), (0.726, 0.251), (0.0092, 0.0123), (1.5, 0.5), (81.3, 18.7)),
    "rrt_star": ((148.72, 12.83), (503, 342), (0.199, 0.223), (0.0605, 0.0135), (14.5, 3.8), (33.1, 4.4)),
    "pso": ((141.22, 4.98), (6040, 0), (1.551, 0.134), (0.0202, 0.0065), (4.8, 1.1), (50.1, 19.3)),
    "apf": ((146.73, 7.64), (27, 5), (0.048, 0.025), (0.2731, 0.2241), (11.6, 2.5), (49.8, 11.9)),
    "hybrid": ((135.11, 0.00), (2383, 22), (0.656, 0.171), (0.0168, 0.0), (4.0, 0.0), (23.1, 0.0)),
    "aco": ((143.23, 1.63), (10027, 8168), (1.000, 0.887), (0.0799, 0.0117), (15.4, 1.8), (50.2, 3.8)),
    "theta_star": ((136.05, 0.01), (1852, 48), (0.325, 0.061), (0.0512, 0.0001), (5.2, 0.4), (33.8, 2.1)),
    "informed_rrt_star": ((140.56, 6.12), (2512, 218), (0.282, 0.156), (0.0418, 0.0072), (11.2, 2.6), (28.5, 3.2)),
})

#: Table 6, the outdoor city (take-off -> D1 ... D6 -> take-off)
TABLE6 = _rows({
    "astar": ((6883.29, 0.00), (11941, 0), (1.757, 0.130), (0.0128, 0.0), (65.0, 0.0), (49.5, 0.0)),
    "ga": ((7998.51, 713.40), (12000, 0), (0.118, 0.027), (0.0052, 0.0030), (15.2, 1.8), (88.6, 12.3)),
    "rrt_star": ((7201.06, 597.10), (5983, 434), (0.332, 0.041), (0.0222, 0.0013), (178.3, 21.0), (28.6, 0.8)),
    "pso": ((6453.60, 2.76), (24240, 0), (2.064, 0.203), (0.0182, 0.0006), (7.3, 0.5), (81.0, 3.3)),
    "apf": ((12057.13, 1686.00), (1795, 489), (0.262, 0.098), (0.0235, 0.0237), (70.0, 7.8), (79.0, 9.3)),
    "hybrid": ((6634.80, 0.00), (8379, 126), (0.969, 0.383), (0.0124, 0.0), (45.0, 0.0), (40.0, 0.0)),
    "aco": ((7487.23, 55.76), (298679, 32360), (22.899, 4.143), (0.0144, 0.0029), (72.0, 5.4), (54.8, 2.4)),
    "theta_star": ((6785.62, 0.02), (9261, 168), (1.452, 0.118), (0.0118, 0.00003), (48.4, 1.2), (42.1, 1.5)),
    "informed_rrt_star": ((6828.35, 235.42), (4238, 286), (0.435, 0.068), (0.0168, 0.0012), (127.5, 15.3), (25.8, 1.2)),
})

#: Table 7, the whole delivery (indoor + outdoor)
TABLE7 = _rows({
    "astar": ((7018.77, 0.00), (12584, 0), (1.951, 0.147), (0.0136, 0.0012), (81.0, 0.0), (48.6, 0.0)),
    "ga": ((8144.70, 720.60), (16500, 1581), (0.781, 0.335), (0.0053, 0.0027), (16.3, 1.4), (90.0, 16.1)),
    "rrt_star": ((7371.03, 588.16), (6444, 721), (0.528, 0.233), (0.0233, 0.0013), (195.4, 22.8), (29.1, 0.9)),
    "pso": ((6580.30, 47.78), (29676, 1910), (3.494, 0.641), (0.0183, 0.0006), (11.5, 1.7), (69.1, 7.6)),
    "apf": ((11968.19, 1618.31), (1879, 483), (0.306, 0.103), (0.0282, 0.0222), (80.2, 9.3), (72.9, 7.7)),
    "hybrid": ((6770.94, 3.26), (8920, 618), (1.409, 0.283), (0.0130, 0.0018), (51.7, 8.5), (37.8, 2.4)),
    "aco": ((7613.56, 82.25), (309863, 32449), (24.066, 4.417), (0.0158, 0.0027), (85.4, 6.1), (54.2, 2.1)),
    "theta_star": ((6921.67, 0.03), (11213, 182), (1.777, 0.179), (0.0122, 0.00003), (54.6, 1.6), (40.3, 1.8)),
    "informed_rrt_star": ((7232.91, 241.54), (6750, 504), (0.717, 0.224), (0.0182, 0.0015), (138.7, 17.9), (26.8, 2.1)),
})

#: Table 8, the ablation on the city: variant -> its stages and mean L, 1-S, A, T (no sd printed)
TABLE8 = {
    "base": {"global": "Standard A*", "local": "Standard APF", "L": 6883.29, "1-S": 0.0128, "A": 49.5, "T": 1.757},
    "variant_1": {"global": "Improved A*", "local": "Standard APF", "L": 6752.45, "1-S": 0.0126, "A": 41.2, "T": 2.315},
    "variant_2": {"global": "Standard A*", "local": "Enhanced APF", "L": 6810.12, "1-S": 0.0127, "A": 48.1, "T": 1.124},
    "hybrid": {"global": "Improved A*", "local": "Enhanced APF", "L": 6634.80, "1-S": 0.0124, "A": 40.0, "T": 0.969},
}

#: Table 9, lambda on the warehouse (15 runs each): L, C, A, T as (mean, sd); 1-S and F means
TABLE9 = {
    0.0: {"L": (132.5, 0.8), "C": (18.2, 1.2), "A": (48.2, 2.5), "1-S": 0.145, "T": (0.62, 0.05), "F": 0.210},
    0.5: {"L": (133.8, 0.7), "C": (12.1, 0.9), "A": (35.6, 1.8), "1-S": 0.098, "T": (0.65, 0.06), "F": 0.180},
    1.0: {"L": (135.1, 0.6), "C": (4.2, 0.5), "A": (23.1, 1.2), "1-S": 0.017, "T": (0.71, 0.07), "F": 0.150},
    1.5: {"L": (136.2, 0.5), "C": (3.1, 0.3), "A": (21.5, 1.0), "1-S": 0.016, "T": (0.75, 0.08), "F": 0.152},
    2.0: {"L": (137.5, 0.6), "C": (3.0, 0.3), "A": (21.0, 0.9), "1-S": 0.016, "T": (0.78, 0.09), "F": 0.155},
    2.5: {"L": (138.0, 0.7), "C": (3.0, 0.3), "A": (20.8, 0.8), "1-S": 0.016, "T": (0.82, 0.10), "F": 0.158},
    3.0: {"L": (138.5, 0.7), "C": (3.0, 0.3), "A": (20.5, 0.8), "1-S": 0.016, "T": (0.85, 0.11), "F": 0.160},
}

TABLES = {5: TABLE5, 6: TABLE6, 7: TABLE7, 8: TABLE8, 9: TABLE9}


#: section 5.4 (robustness, S (102, 102, 3) -> D1 (43.5, 849.5, 30) in the city), as its text
#: gives them; "basic"/"baseline" are its comparison methods. Its own figures break its own
#: limits: a swing of 24.2 deg where atan(0.25) allows 14.0, a curvature of 0.5454 1/m against
#: 0.5, and a lateral load of 0.767 g against its 0.3 g threshold.
SECTION_5_4 = {
    "dynamic_obstacle": {
        "intruder": {"radius_m": 20.0, "speed_m_s": 10.0, "z_m": 55.0, "from": (10, 480, 55), "to": (180, 480, 55)},
        "basic_apf": {"L_m": 1112.1, "swing_max_deg": 46.1},
        "hybrid": {"L_m": 765.8, "planning_s": 0.13, "swing_max_deg": 24.2, "swing_mean_deg": 8.04,
                   "min_distance_m": 186.9},
    },
    "noisy_points": {
        "clean_L_m": 767.9, "sample_spacing_m": 5.0, "sigma_m": 8.0, "points": 150,
        "baseline": {"L_m": 2824.2, "kappa_max": 1.6362, "heading_rate_mean_deg_s": 72.0, "heading_rate_max_deg_s": 263.8},
        "hybrid": {"L_m": 839.4, "kappa_max": 0.5454, "heading_rate_mean_deg_s": 21.2, "heading_rate_max_deg_s": 252.9,
                   "control_interval_m": 25.0},
    },
    "wind_gust": {
        "A_m": 40.0, "centre": 0.40, "width": 0.10, "L_m": 750.0, "sensor_sigma_m": 2.5, "threshold_g": 0.3,
        "basic_apf": {"deviation_max_m": 45.3, "a_lat_max_g": 121.231, "a_lat_rms_g": 11.352},
        "hybrid": {"deviation_max_m": 40.0, "a_lat_max_g": 0.767, "a_lat_rms_g": 0.128, "control_interval_m": 30.0},
    },
}
