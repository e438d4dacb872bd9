"""The BatchedWorld protocol: every world kind implements it, and the runner needs nothing else."""

import re
from pathlib import Path

import numpy as np
import pytest

from hrc.envs import make_batched
from hrc.envs.hidden_world import HiddenEVWorld
from hrc.envs.protocol import BatchedWorld
from hrc.policies import HierarchicalDQN, HierarchicalRunner, PolicyConfig
from hrc.policies.memory import EpisodeMemory

SPECS = ("minicraft", "minecraft:goal=iron", "tree:b=2,d=3", "minicraft:hidden=stone", "tree:b=2,d=3,hidden=1")
PROTOCOL_MEMBERS = frozenset(BatchedWorld.__annotations__) | {
    n for n in vars(BatchedWorld) if not n.startswith("_")}


@pytest.mark.parametrize("spec", SPECS)
def test_every_world_kind_is_a_batched_world(spec):
    world = make_batched(spec, 3, 0)
    assert isinstance(world, BatchedWorld)
    assert isinstance(EpisodeMemory(world), BatchedWorld)  # the agent's view with episode memory too
    # every member is really there (not just declared): read each one
    for name in PROTOCOL_MEMBERS:
        getattr(world, name)


def test_an_object_missing_a_member_is_not_a_batched_world():
    # the check is not vacuous: the synthetic world without its `visible` capability fails it
    class Partial:
        pass

    world = make_batched("tree:b=2,d=3", 2, 0)
    partial = Partial()
    for name in PROTOCOL_MEMBERS - {"visible"}:
        setattr(partial, name, getattr(world, name))
    assert not isinstance(partial, BatchedWorld)


def test_capabilities_have_neutral_values_on_fully_observed_worlds():
    craft, synth = make_batched("minicraft", 2, 0), make_batched("tree:b=2,d=3", 2, 0, noise=0.2)
    for w in (craft, synth):
        assert w.hidden_names == () and w.full_graph is None and w.notes_for(["x"]) == []
        assert w.visible.tolist() == list(range(w.n_subgoals))
    assert craft.noise is None and craft.book is not None and craft.agent_pos.shape == (2, 2)
    assert synth.noise == 0.2 and synth.book is None and synth.counts is None
    assert synth.agent_pos is None and synth.describe_layout is None
    hidden = make_batched("minicraft:hidden=stone", 2, 0)
    assert isinstance(hidden, HiddenEVWorld)
    assert hidden.hidden_names == ("stone",) and hidden.full_graph is not None
    assert "stone" not in hidden.ev_names and len(hidden.visible) == hidden.n_subgoals == craft.n_subgoals - 1


def test_use_generator_makes_the_world_draw_from_that_generator():
    # two worlds given generators in the same state draw the same layouts; a different state, different ones
    a, b, c = (make_batched("minicraft", 4, s) for s in (1, 2, 3))
    a.use_generator(np.random.default_rng(7)); b.use_generator(np.random.default_rng(7))
    c.use_generator(np.random.default_rng(8))
    a.reset(); b.reset(); c.reset()
    assert a.get_state()["objects"].tolist() == b.get_state()["objects"].tolist()
    assert a.get_state()["objects"].tolist() != c.get_state()["objects"].tolist()


class _ProtocolOnly:
    """A world seen through the protocol alone: any other attribute (private fields included) raises."""

    def __init__(self, world):
        self._world = world

    def __getattr__(self, name):
        if name not in PROTOCOL_MEMBERS:
            raise AttributeError(f"the runner read {name!r}, which BatchedWorld does not declare")
        return getattr(self._world, name)


@pytest.mark.parametrize("spec", ["tree:b=1,d=3", "minicraft"])
def test_the_runner_works_through_the_protocol_alone(spec):
    world = _ProtocolOnly(make_batched(spec, 4, 0))
    cfg = PolicyConfig(replay_capacity=2_000, replay_capacity_high=1_000)
    learner = HierarchicalDQN(world.obs_dim, world.n_subgoals, world.n_actions, cfg, seed=0)
    runner = HierarchicalRunner(world, learner, cfg, np.random.default_rng(0))
    goals = iter([0, 0, 0, 0, 0, 0])
    reported = []
    probes = runner.run_attempts(lambda k: np.array([g for _, g in zip(range(k), goals)], dtype=np.int64),
                                 lambda g, ok, steps: reported.extend(steps.tolist()), learn=False,
                                 explore_goals=np.zeros(world.n_subgoals, dtype=bool), evaluation=True)
    # six attempts each ended within the step limit, and the probes are exactly their steps
    assert len(reported) == 6 and all(1 <= s <= world.max_steps for s in reported)
    assert probes == sum(reported)
    out = runner.sample([], n_trajectories=4, delta=5, learn=False)
    assert out.explore_probes == 4 * 5 and out.trajectories == 4


def test_no_module_reads_a_worlds_private_fields_from_outside():
    # the world modules own their fields; everyone else goes through BatchedWorld or a public method
    root = Path(__file__).resolve().parents[1]
    offenders = []
    for path in list((root / "hrc").rglob("*.py")) + list((root / "app").rglob("*.py")):
        if path.name in ("crafting.py", "synthetic.py") and path.parent.name == "envs":
            continue
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if re.search(r"\bworld\._[a-z]|\bw\._[a-z]", line) or re.search(r"(has|get)attr\((self\.)?world,", line):
                offenders.append(f"{path.relative_to(root)}:{k}: {line.strip()}")
    assert offenders == []
