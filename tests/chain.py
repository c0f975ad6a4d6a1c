"""A body of straight links with known joint angles, as tracked spine points: the truth the
segmentation tests measure against."""

import numpy as np


def chain(angles, d=1.0, head=1.2, extra=4, per_link=3):
    """A straight-link body along -x with the given joint angles (rad), as spine points."""
    heading = np.concatenate([[0.0], -np.cumsum(np.concatenate([angles, np.zeros(extra)]))])
    forward = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    joints = np.vstack([[0.0, 0.0], -np.cumsum(d * forward[1:], axis=0)])
    f = np.arange(per_link) / per_link
    spine = joints[:-1, None] + f[None, :, None] * (joints[1:, None] - joints[:-1, None])
    spine = np.vstack([spine.reshape(-1, 2), joints[-1:]])
    mid = 0.5 * (joints[4] + joints[5])
    left = np.array([-forward[5, 1], forward[5, 0]])
    return head * forward[0], spine, mid + 0.3 * left, mid - 0.3 * left
