"""Fig. 6 in simulation: snapshots of the opening (red) and the grippers (yellow) around the body (blue)
over one trial, one row per controller."""
import numpy as np

SNAPSHOTS = 5


def _view_basis(axis_direction):
    """A camera elevation/azimuth that looks at the body from the side of the insertion axis."""
    axis = np.asarray(axis_direction, dtype=float)
    if abs(axis[2]) > 0.7:         # vertical insertion (head): look from slightly above
        return 20, -60
    return 15, -120                # horizontal insertion (hand)


def trajectory_figure(rows, scenario, path):
    """rows: recorded trial rows (one per controller) with a 'trajectory' entry; writes a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(3.0 * SNAPSHOTS, 3.0 * len(rows)))
    for row_index, row in enumerate(rows):
        trajectory = row['trajectory']
        openings, grippers, body = trajectory['openings'], trajectory['grippers'], trajectory['body']
        frames = np.unique(np.linspace(0, len(openings) - 1, SNAPSHOTS).round().astype(int))
        everything = np.concatenate([body, openings.reshape(-1, 3), grippers.reshape(-1, 3)])
        centre = (everything.max(axis=0) + everything.min(axis=0)) / 2
        half = (everything.max(axis=0) - everything.min(axis=0)).max() / 2
        shown_body = body[np.linspace(0, len(body) - 1, min(len(body), 300)).astype(int)]
        elevation, azimuth = _view_basis(trajectory['axis_direction'])
        for column, frame in enumerate(frames):
            ax = fig.add_subplot(len(rows), SNAPSHOTS, row_index * SNAPSHOTS + column + 1, projection='3d')
            ax.scatter(*shown_body.T, s=2, c='tab:blue', alpha=0.35, depthshade=False)
            loop = np.concatenate([openings[frame], openings[frame][:1]])
            ax.plot(*loop.T, c='red', lw=1.8)
            ax.scatter(*grippers[frame].T, s=40, c='gold', edgecolors='k', depthshade=False)
            for axis_set, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
                axis_set(c - half, c + half)
            ax.set_box_aspect((1, 1, 1))
            ax.view_init(elevation, azimuth)
            ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
            title = f'step {frame}'
            if column == 0:
                outcome = 'success' if row['success'] else row['failure']
                title = f'{row["controller"]} ({outcome})\n' + title
            ax.set_title(title, fontsize=9)
    fig.suptitle(f'{scenario}: opening (red) and grippers (yellow) around the body (blue), trial 0', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
