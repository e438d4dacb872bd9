"""The single-world fast path of a crafting world: world 0 of a B = 1 world stepped in plain Python.

A single Gymnasium env steps one world per call, where numpy's per-call overhead outweighs the
work; :meth:`SingleWorldFastPath.step_one` applies the same rules from plain-Python copies of the
same tables and keeps the numpy state in sync, so batch and single world never differ.

:class:`SingleWorldFastPath` is a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`.
"""

from __future__ import annotations

import numpy as np

from hrc.envs.crafting_actions import PICKUP_ACTION


class SingleWorldFastPath:
    """``step_one`` and its plain-Python state (a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`)."""

    def _refresh_fast_path(self) -> None:
        self._py_obj0 = self._obj[0].tolist()
        self._feat0 = self._feat[0].astype(np.float32)
        self._sync_fast_path()

    def _sync_fast_path(self) -> None:
        self._py_pos = int(self._pos[0])
        self._py_bits = int(self._bits[0])
        self._py_t = int(self._t[0])
        self._pack0 = ((self._py_bits >> self._shifts) & 1).astype(np.float32)

    def step_one(self, action: int) -> tuple[np.ndarray, int, int, int]:
        """World 0 of a B = 1 world, in plain Python (the single Gymnasium env's lean path).

        Same rules and tables as :meth:`step`; returns (obs (obs_dim,) float32, item bits,
        t, object type under the agent or -1).
        """
        if self.num_envs != 1:
            raise RuntimeError("step_one is the B = 1 fast path; use step() for batches")
        a = int(action)
        pos = self._py_next[self._py_pos][a]
        under = self._py_obj0[pos]
        self._py_pos = pos
        self._py_t += 1
        bits = self._py_bits
        key = self._py_act_key[under + 1][a]
        if key:
            gained = 0
            for req, bit in self._py_recipes[key]:
                if bits & req == req:
                    gained |= bit
            if gained & ~bits:
                bits |= gained
                self._py_bits = bits
                self._pack0 = ((bits >> self._shifts) & 1).astype(np.float32)
                self._bits[0] = bits
        self._acted[0] = a >= PICKUP_ACTION and under >= 0
        self._pos[0] = pos
        self._t[0] = self._py_t
        self._last_action[0] = a
        obs = np.concatenate((self._feat0[pos], self._pack0))
        return obs, bits, self._py_t, under
