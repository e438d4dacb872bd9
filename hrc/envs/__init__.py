"""Environments: crafting worlds from recipe books (2D-Minecraft, Mini-Craft), the synthetic
A-SCM world, their batched numpy cores, the oracle controller and env spec strings.

Importing this package registers the Gymnasium ids ``hrc/Minecraft2D-v0``,
``hrc/MiniCraft-v0``, ``hrc/CraftingWorld-v0`` and ``hrc/SubgoalGraph-v0``.
"""

from hrc.envs.recipes import (MapObject, Recipe, RecipeBook, builtin_book, load_recipe_book,
                              recipe_book_from_bytes, recipe_book_from_json)
from hrc.envs.crafting import ACTION_NAMES, BatchedCraftingWorld
from hrc.envs.synthetic import BatchedSyntheticWorld
from hrc.envs.specs import (ENV_SPECS, EnvSpec, ground_truth_graph, make_batched, parse_env_spec,
                            world_args)
from hrc.envs.oracle import CraftingOracle, SyntheticOracle, oracle_controller, plan_sets
from hrc.envs.gym_envs import (ENV_IDS, CraftingEnv, MiniCraftEnv, Minecraft2DEnv, SubgoalGraphEnv,
                               make_env, register_envs)

register_envs()

__all__ = [
    "MapObject", "Recipe", "RecipeBook", "builtin_book", "load_recipe_book", "recipe_book_from_bytes",
    "recipe_book_from_json", "ACTION_NAMES", "BatchedCraftingWorld", "BatchedSyntheticWorld",
    "ENV_SPECS", "EnvSpec", "ground_truth_graph", "make_batched", "parse_env_spec", "world_args",
    "CraftingOracle", "SyntheticOracle", "oracle_controller", "plan_sets",
    "ENV_IDS", "CraftingEnv", "MiniCraftEnv", "Minecraft2DEnv", "SubgoalGraphEnv", "make_env", "register_envs",
]
