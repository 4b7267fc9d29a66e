"""PNG pictures of plans: the maze, start, goal, coarse subgoals, the chosen dense plan and the executed path; for
manipulation, each object's distance to its goal along the episodes."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mcplanner.storage import atomic_path  # noqa: E402


def save_png(fig, path):
    """Write the figure as PNG atomically and free it."""
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format='png', dpi=110)
    plt.close(fig)


def draw_maze(ax, geometry):
    m = geometry.maze_map
    u = geometry.unit
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            if m[i, j] == 1:
                x, y = geometry.ij_to_xy((i, j))
                ax.add_patch(plt.Rectangle((x - u / 2, y - u / 2), u, u, color='0.35', lw=0))
    x0, y0 = geometry.ij_to_xy((0, 0))
    x1, y1 = geometry.ij_to_xy((m.shape[0] - 1, m.shape[1] - 1))
    ax.set_xlim(x0 - u / 2, x1 + u / 2)
    ax.set_ylim(y0 - u / 2, y1 + u / 2)
    ax.set_aspect('equal')
    ax.set_xticks([])
    ax.set_yticks([])


def plot_plan(path, geometry, start, goal, coarse=None, dense=None, executed=None, title=''):
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_maze(ax, geometry)
    if executed is not None:
        ax.plot(executed[:, 0], executed[:, 1], '-', color='tab:blue', lw=1.2, alpha=0.8, label='executed')
    if coarse is not None:
        ax.plot(coarse[:, 0], coarse[:, 1], 'o--', color='tab:orange', ms=3, lw=0.8, label='coarse plan')
    if dense is not None:
        ax.plot(dense[:, 0], dense[:, 1], '.-', color='tab:green', ms=3, lw=1.0, label='dense plan')
    ax.plot(*start[:2], 'o', color='k', ms=8, label='start')
    ax.plot(*goal[:2], '*', color='tab:red', ms=14, label='goal')
    ax.legend(loc='upper right', fontsize=7, framealpha=0.8)
    ax.set_title(title, fontsize=9)
    save_png(fig, path)


def plot_episodes(path, geometry, paths, goals, success, title=''):
    """Every episode of one task: executed paths, green where the env reported success, red (ending in an x)
    where it did not, so that where failures get stuck is visible at a glance."""
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_maze(ax, geometry)
    for p, ok in zip(paths, success, strict=True):
        color = 'tab:green' if ok else 'tab:red'
        ax.plot(p[:, 0], p[:, 1], '-', color=color, lw=0.8, alpha=0.5)
        if not ok:
            ax.plot(*p[-1, :2], 'x', color=color, ms=6)
    ax.plot(*paths[0][0, :2], 'o', color='k', ms=8, label='start (first episode)')
    ax.plot(*goals[0][:2], '*', color='tab:blue', ms=14, label='goal (first episode)')
    ax.legend(loc='upper right', fontsize=7, framealpha=0.8)
    ax.set_title(f'{title}: {int(np.sum(success))} of {len(paths)} succeed', fontsize=9)
    save_png(fig, path)


def plot_object_errors(path, episodes, success, threshold, title=''):
    """Every episode of one manipulation task: each object's distance to its goal over time (one panel per object,
    data/objects.object_errors; `episodes` holds one {label: [T]} per episode), green where the env reported
    success, red where it did not; the env's success threshold (metres) dashed."""
    labels = list(episodes[0])
    fig, axes = plt.subplots(1, len(labels), figsize=(3.2 * len(labels), 3), squeeze=False)
    for ax, label in zip(axes[0], labels, strict=True):
        for errors, ok in zip(episodes, success, strict=True):
            ax.plot(errors[label], '-', color='tab:green' if ok else 'tab:red', lw=0.8, alpha=0.5)
        if label == 'buttons':
            ax.set_ylabel('buttons not in their goal state')
        else:
            ax.axhline(threshold, color='k', ls='--', lw=0.8, label=f'success ({threshold} m)')
            ax.set_ylabel('distance to goal (m)')
            ax.legend(loc='upper right', fontsize=7)
        ax.set_xlabel('step')
        ax.set_title(label, fontsize=9)
    fig.suptitle(f'{title}: {int(np.sum(success))} of {len(episodes)} succeed', fontsize=9)
    save_png(fig, path)


def plot_frames(path, steps, frames, goal, title=''):
    """One episode as a strip: its rendered frames at `steps`, then the goal's rendering."""
    fig, axes = plt.subplots(1, len(frames) + 1, figsize=(1.9 * (len(frames) + 1), 2.2))
    for ax, image, label in zip(axes, [*frames, goal], [f'step {t}' for t in steps] + ['goal'], strict=True):
        ax.imshow(image)
        ax.set_title(label, fontsize=8)
        ax.axis('off')
    fig.suptitle(title, fontsize=9)
    save_png(fig, path)


def plot_success_bars(path, per_task, title=''):
    fig, ax = plt.subplots(figsize=(5, 3))
    names = list(per_task)
    means = [np.mean(per_task[n]) for n in names]
    stds = [np.std(per_task[n]) for n in names]
    ax.bar(names, means, yerr=stds, color='tab:blue', capsize=3)
    ax.set_ylim(0, 100)
    ax.set_ylabel('success %')
    ax.set_title(title, fontsize=9)
    save_png(fig, path)
