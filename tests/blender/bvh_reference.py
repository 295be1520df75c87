"""A tiny BVH reader with its own forward kinematics (numpy only, no Blender).

The reference the analysis is checked against: joint positions straight from the file's
offsets and channels (BVH: Y up, rotation channels applied in the order listed, each a
rotation of the joint's frame, R = R_c1 R_c2 R_c3), in file units.
"""

import numpy as np


def _rot(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    n = len(a)
    r = np.zeros((n, 3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    r[:, i, i] = 1.0
    r[:, j, j] = c
    r[:, k, k] = c
    r[:, j, k] = -s
    r[:, k, j] = s
    return r


class Bvh:
    def __init__(self, path: str):
        self.names, self.parents, self.offsets, self.channels = [], [], [], []
        with open(path) as fh:
            text = fh.read()
        head, motion = text.split("MOTION", 1)
        stack, end = [], False
        for line in head.splitlines():
            w = line.split()
            if not w:
                continue
            if w[0] in ("ROOT", "JOINT"):
                self.names.append(w[1])
                self.parents.append(stack[-1] if stack else -1)
                self.offsets.append(np.zeros(3))
                self.channels.append([])
                stack.append(len(self.names) - 1)
            elif w[0] == "End":
                end = True
            elif w[0] == "OFFSET" and not end:
                self.offsets[stack[-1]] = np.array([float(v) for v in w[1:4]])
            elif w[0] == "CHANNELS":
                self.channels[stack[-1]] = w[2:]
            elif w[0] == "}":
                if end:
                    end = False
                else:
                    stack.pop()
        lines = motion.strip().splitlines()
        self.frame_time = float(lines[1].split()[-1])
        self.data = np.array([[float(v) for v in ln.split()] for ln in lines[2:] if ln.strip()])

    def positions(self, rows=None) -> dict:
        """{joint: (n, 3) positions in file units (Y up)} for the motion rows ``rows``."""
        data = self.data if rows is None else self.data[rows]
        n = len(data)
        col = 0
        world_r, world_p = [], []
        for j in range(len(self.names)):
            r = np.tile(np.eye(3), (n, 1, 1))
            t = np.tile(self.offsets[j], (n, 1))
            for ch in self.channels[j]:
                v = data[:, col]
                col += 1
                if ch.endswith("position"):
                    t = t + 0.0  # the root's position replaces its offset below
                    t[:, "XYZ".index(ch[0])] = v + self.offsets[j]["XYZ".index(ch[0])]
                else:
                    r = r @ _rot(ch[0], v)
            p = self.parents[j]
            if p < 0:
                world_r.append(r)
                world_p.append(t)
            else:
                world_p.append(world_p[p] + np.einsum("nij,nj->ni", world_r[p], t))
                world_r.append(world_r[p] @ r)
        return dict(zip(self.names, world_p, strict=True))
