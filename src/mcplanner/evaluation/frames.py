"""Rendered frames of a manipulation episode: its env made again with an offscreen renderer, reset as the evaluation
reset it (same seed and task: the same start), and its executed actions replayed. MuJoCo steps
are deterministic, so the replay passes through the evaluated states; `replay` returns how far its last
observation lies from the logged one as the check.

MuJoCo chooses its OpenGL backend when it is first imported: without a display, mcplanner/__init__.py asks for EGL
(Mesa's software EGL renders on a CPU-only machine). Where no backend works, the caller skips the frames and
says why."""

import numpy as np

from mcplanner.env_reset import seeded_reset
from mcplanner.evaluation.protocol import make_eval_env


class RenderUnavailable(RuntimeError):
    """No OpenGL backend renders here (the message says which one MuJoCo tried and how to choose another)."""


def frame_steps(length, count):
    """`count` steps from 0 to `length` (both ends), evenly spaced and distinct."""
    return sorted({int(round(x)) for x in np.linspace(0, length, count)})


def replay(dataset, reset, actions, count=6, size=200):
    """(steps, frames [count, size, size, 3] uint8, goal frame, last observation) of the episode reset with
    `reset` (its protocol kwargs) that executed `actions` [T, act]."""
    try:
        env = make_eval_env(dataset, render_mode='rgb_array', width=size, height=size)
        _, info = seeded_reset(env, reset['seed'], {**reset.get('options', {}), 'render_goal': True})
    except Exception as e:  # MuJoCo raises FatalError or OpenGL errors that name the backend
        raise RenderUnavailable(
            f'MuJoCo could not render offscreen ({type(e).__name__}: {e}); set MUJOCO_GL to egl or osmesa'
        ) from e
    steps = frame_steps(len(actions), count)
    frames, ob = [], None
    for t in range(len(actions) + 1):
        if t in steps:
            frames.append(env.render())
        if t < len(actions):
            ob, *_ = env.step(np.asarray(actions[t]))
    goal = info['goal_rendered']
    env.close()
    return steps, np.stack(frames), goal, ob
