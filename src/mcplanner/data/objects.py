"""The objects a manipulation task is about, read from OGBench's state vector, for pictures of what an episode did.

OGBench's manipspace states (ob_type 'states') begin with the arm: joint positions (6) and velocities (6), the
effector's xyz (3) and yaw as cos, sin (2), the gripper's opening and contact (2). Then per cube its xyz (3),
quaternion (4) and yaw cos, sin (2); per button a one-hot state (2), its position and velocity; scene ends with the
drawer's and the window's position and velocity. Positions are stored scaled (xyz: offset from the table's centre
x 10, drawer x 18, window x 15); the errors here undo the scaling, so they are in metres, the unit of the env's
success threshold (0.04 for cubes, drawer and window; a button must be in its goal state).
"""

import numpy as np

PROPRIO = 19
EFFECTOR = slice(12, 15)  # the effector's scaled xyz inside the arm's 19 dims
CUBE = 9  # xyz, quaternion, yaw cos and sin
BUTTON = 4  # one-hot state (2), position, velocity
XYZ_SCALE, DRAWER_SCALE, WINDOW_SCALE = 10.0, 18.0, 15.0
THRESHOLD = 0.04  # metres: what the env calls success for a cube, the drawer and the window
MOVED = 0.01  # metres an object's distance to its goal must change by for an episode to have moved it

# env name stem -> (cubes, buttons, drawer and window)
SCENES = {
    'cube-single': (1, 0, False),
    'cube-double': (2, 0, False),
    'cube-triple': (3, 0, False),
    'cube-quadruple': (4, 0, False),
    'scene': (1, 2, True),
    'puzzle-3x3': (0, 9, False),
    'puzzle-4x4': (0, 16, False),
    'puzzle-4x5': (0, 20, False),
    'puzzle-4x6': (0, 24, False),
}


def layout(env_name):
    """(cubes, buttons, drawer and window) of a manipspace env, e.g. 'cube-double-v0'."""
    stem = env_name.rsplit('-v', 1)[0]
    if stem not in SCENES:
        raise ValueError(f'{env_name} is not a manipspace env with a known state layout ({", ".join(SCENES)})')
    return SCENES[stem]


def state_dim(env_name):
    cubes, buttons, fixtures = layout(env_name)
    return PROPRIO + CUBE * cubes + BUTTON * buttons + (4 if fixtures else 0)


def cube_xyz(env_name, states):
    """Each cube's position in metres (offset from the table's centre): states [..., D] -> [..., cubes, 3]."""
    cubes = layout(env_name)[0]
    states = np.asarray(states, np.float64)
    at = [PROPRIO + CUBE * i + j for i in range(cubes) for j in range(3)]
    return states[..., at].reshape(states.shape[:-1] + (cubes, 3)) / XYZ_SCALE


def effector_xyz(states):
    """The effector's position in metres, on the cubes' scale: states [..., D] -> [..., 3]."""
    return np.asarray(states, np.float64)[..., EFFECTOR] / XYZ_SCALE


def object_errors(env_name, states, goal):
    """How far each object is from its goal along an episode: states [T, D], goal [D] -> {label: [T]}.
    'cube i': distance in metres; 'buttons': how many buttons are not in their goal state; 'drawer', 'window':
    distance in metres."""
    cubes, buttons, fixtures = layout(env_name)
    states, goal = np.asarray(states, np.float64), np.asarray(goal, np.float64)
    if states.shape[-1] != state_dim(env_name):
        raise ValueError(f'{env_name} states have {state_dim(env_name)} dims, got {states.shape[-1]}')
    out = {}
    cube_errors = np.linalg.norm(cube_xyz(env_name, states) - cube_xyz(env_name, goal), axis=-1)  # [T, cubes]
    for i in range(cubes):
        out[f'cube {i + 1}'] = cube_errors[:, i]
    first = PROPRIO + CUBE * cubes
    if buttons:
        on = lambda x: x[..., [first + BUTTON * j + 1 for j in range(buttons)]] > 0.5  # noqa: E731  one-hot slot 1
        out['buttons'] = np.sum(on(states) != on(goal), axis=1).astype(np.float64)
    if fixtures:
        rest = first + BUTTON * buttons
        out['drawer'] = np.abs(states[:, rest] - goal[rest]) / DRAWER_SCALE
        out['window'] = np.abs(states[:, rest + 2] - goal[rest + 2]) / WINDOW_SCALE
    return out


def episode_progress(errors):
    """One episode's object_errors -> {label: (moved, closest)}: whether the object's distance to its goal ever
    left its start value by more than MOVED (buttons: by one button), and the smallest it reached."""
    out = {}
    for label, e in errors.items():
        moved = np.abs(e - e[0]).max() > (0.5 if label == 'buttons' else MOVED)
        out[label] = (bool(moved), float(e.min()))
    return out
