"""TEST-ONLY stand-in for ``halfjoint.Simulation`` while the binding is being written.

Static torques come from the real Skeleton; the fatigue update is MODEL.md 4's exact
integrator with Tbar = T and a constant strength. No IK. Never shipped.
"""

import copy

import numpy as np


def mht(T):
    return 60.0 * np.exp(2.70 - 0.0448 * 100.0 * T)


class StandInSimulation:
    def __init__(self, skeleton, strength=None, **options):
        self.sk = skeleton
        self.opts = options
        n = skeleton.n_dofs
        self.q = np.zeros(n)
        self.f = np.zeros(2 * n)
        self.loads, self.gravity, self.supports = [], (0, 0, -9.81), []
        self.tasks = []
        self._rest_heads = None

    @property
    def angles(self):
        return self.q.copy()

    def set_angles(self, q):
        self.q = np.array(q, dtype=float)

    def set_fatigue(self, f):
        self.f = np.array(f, dtype=float)

    def add_position_task(self, bone, point, priority, target=None, weight=1.0, **kw):
        self.tasks.append([bone, point, target, True])
        return len(self.tasks) - 1

    def set_target(self, tid, target):
        self.tasks[tid][2] = target

    def set_task_enabled(self, tid, flag):
        self.tasks[tid][3] = flag

    def set_loads(self, loads=(), gravity=(0, 0, -9.81), supports=()):
        self.loads, self.gravity, self.supports = list(loads), gravity, list(supports)

    def save_state(self):
        return copy.deepcopy((self.q, self.f))

    def restore_state(self, s):
        self.q, self.f = copy.deepcopy(s)

    def _current(self, bone, rest_point):
        if self._rest_heads is None:
            self.sk.set_angles(np.zeros(self.sk.n_dofs))
            self._rest_heads = self.sk.heads()
        self.sk.set_angles(self.q)
        R = self.sk.bone_rotations()[bone]
        h = self.sk.heads()[bone]
        return h + R @ (np.asarray(rest_point) - self._rest_heads[bone])

    def _outputs(self, dt_sim):
        loads = [(b, self._current(b, p), f) for b, p, f in self.loads]
        sups = [(b, self._current(b, p)) for b, p in self.supports]
        self.sk.set_angles(self.q)
        tau_m = self.sk.muscle_torques(loads=loads, gravity=self.gravity, supports=sups)
        tau = np.zeros(2 * len(tau_m))
        tau[0::2] = np.maximum(tau_m, 0)
        tau[1::2] = np.maximum(-tau_m, 0)
        st0 = np.full_like(tau, 40.0)
        st = st0 * (1 - 0.3 * np.clip((self.f - 0.4) / 0.6, 0, 1))
        T = tau / st
        Ff = np.clip((T - 0.15) / 0.15, 0, 1)
        Rf = np.clip(1 - T / 0.15, 0, 1)
        m = mht(T)
        if dt_sim:
            f = np.where(Ff > 0, self.f + dt_sim * Ff / m, self.f - dt_sim * Rf / m)
            self.f = np.clip(f, 0, 1)
        return {
            "angles": self.q.copy(),
            "torque": tau,
            "st0": st0,
            "strength": st,
            "normalized_torque": T,
            "mht": m,
            "fatigue_factor": Ff,
            "recovery_factor": Rf,
            "mean_normalized_torque": T,
            "mdr": m * self.f,
            "fatigue": self.f.copy(),
            "overloaded": (T > 1).astype(float),
            "exhausted": (self.f >= 1).astype(float),
            "muscle_torque": tau_m,
            "task_errors": np.zeros(len(self.tasks)),
            "iterations": 0,
            "time": 0.0,
            "active_guards": 0,
        }

    def step(self, dt_anim, dt_sim, goals=None, loads=None):
        return self._outputs(dt_sim)

    def evaluate(self):
        return self._outputs(0.0)


def install(module):
    module.Simulation = StandInSimulation
