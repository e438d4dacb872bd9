"""Importing this module builds one throwaway engine on a tiny world (its only effect).

The engine imports much of its stack lazily (torch.optim pulls in torch._dynamo and sympy when the
first optimiser is made; SSD pulls in scikit-learn and scipy): measured 2 s of CPU on the first
engine build of a process even after ``hrc.engine.engine`` was imported. The fork server of "Run to
end" can only *import* modules before it forks workers, so this module's import is the warm-up;
the app's warm-up thread imports it too, so the first Step does not pay it. The engine built here
is dropped at once: no state is shared.
"""

from __future__ import annotations


def build_throwaway_engine() -> None:
    from hrc.engine import HRCConfig, HRCEngine

    HRCEngine(HRCConfig(env="tree:b=1,d=2,seed=0", budget=1_000))


build_throwaway_engine()
