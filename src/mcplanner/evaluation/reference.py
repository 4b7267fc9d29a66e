"""Published success rates (%) to print beside ours (shared/REFERENCE.md; the paper's Table 1 and ablations)."""

# dataset: (paper's MCPlanner, best published, who)
PUBLISHED = {
    'pointmaze-medium-navigate-v0': (86, 91, 'GCIQL+TTGS'),
    'pointmaze-large-navigate-v0': (81, 88, 'GCIQL+TTGS'),
    'pointmaze-giant-navigate-v0': (68, 92, 'GCIQL+TTGS'),
    'pointmaze-teleport-navigate-v0': (45, 45, 'GCIVL'),
    'pointmaze-medium-stitch-v0': (81, 80, 'QRL'),
    'pointmaze-large-stitch-v0': (73, 84, 'QRL'),
    'pointmaze-giant-stitch-v0': (59, 98, 'GCIQL+TTGS'),
    'pointmaze-teleport-stitch-v0': (42, 44, 'GCIVL'),
    'antmaze-medium-navigate-v0': (72, 96, 'GAS'),
    'antmaze-large-navigate-v0': (65, 93, 'GAS'),
    'antmaze-giant-navigate-v0': (48, 77, 'OTA'),
    'antmaze-teleport-navigate-v0': (41, 53, 'CRL'),
    'antmaze-medium-stitch-v0': (68, 98, 'GAS'),
    'antmaze-large-stitch-v0': (61, 96, 'GAS'),
    'antmaze-giant-stitch-v0': (44, 88, 'GAS'),
    'antmaze-teleport-stitch-v0': (38, 39, 'GCIVL'),
    'cube-single-play-v0': (45, 72, 'SAW'),
    'cube-double-play-v0': (35, 45, 'ORS'),
    'cube-triple-play-v0': (17, 37, 'ORS'),
    'cube-quadruple-play-v0': (0, 0, 'OGBench baselines'),
    'scene-play-v0': (70, 80, 'ORS'),
    'puzzle-3x3-play-v0': (62, 95, 'GCIQL'),
    'puzzle-4x4-play-v0': (32, 92, 'published'),
    'puzzle-4x5-play-v0': (16, 20, 'published'),
    'puzzle-4x6-play-v0': (14, 20, 'published'),
}

# The paper's ablations on PointMaze navigate (mean over its seeds; bench/ablations.py), each in its table's column
# order: Table 2 (MCPlanner, MCPlanner-2, w/o L_MS, w/o OT), Table 3 (K 2 / 5 / 10), Table 5 (MCPlanner, w/o L_ctrl),
# Table 6 (r 0 / 2 / 4). Figure 3 (N) gives no numbers.
ABLATIONS = {
    'pointmaze-medium-navigate-v0': {
        'table2': (86, 67, 79, 81),
        'table3': (79, 86, 87),
        'table5': (86, 85),
        'table6': (81, 86, 87),
    },
    'pointmaze-large-navigate-v0': {
        'table2': (81, 60, 72, 75),
        'table3': (71, 81, 81),
        'table5': (81, 78),
        'table6': (75, 81, 82),
    },
    'pointmaze-giant-navigate-v0': {
        'table2': (68, 45, 57, 61),
        'table3': (55, 68, 69),
        'table5': (68, 64),
        'table6': (61, 68, 69),
    },
    'pointmaze-teleport-navigate-v0': {
        'table2': (45, 21, 32, 39),
        'table3': (29, 45, 45),
        'table5': (45, 41),
        'table6': (39, 45, 46),
    },
}
