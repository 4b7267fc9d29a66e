"""Published success rates (%) to print beside ours (shared/REFERENCE.md; the paper's Table 1)."""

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
