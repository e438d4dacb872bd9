"""HRC Explorer: Hierarchical RL with Targeted Causal Interventions (Khorasani et al., ICML 2025).

Importing ``hrc`` registers the Gymnasium ids (as MiniGrid does on its top-level import),
so ``import hrc; gymnasium.make("hrc/Minecraft2D-v0")`` works. The ids use string entry
points: nothing of the worlds is imported until an env is made, so the import stays cheap
(gymnasium itself, which every ``hrc`` command imports anyway).
"""

GYM_ENVS = {
    "minecraft": ("hrc/Minecraft2D-v0", "hrc.envs.gym_envs:Minecraft2DEnv"),
    "minicraft": ("hrc/MiniCraft-v0", "hrc.envs.gym_envs:MiniCraftEnv"),
    "recipes": ("hrc/CraftingWorld-v0", "hrc.envs.gym_envs:CraftingEnv"),
    "synthetic": ("hrc/SubgoalGraph-v0", "hrc.envs.gym_envs:SubgoalGraphEnv"),
}
"""Every Gymnasium env of the package, the one table: the world kind it serves, its id, its entry
point (``hrc.envs.ENV_IDS`` and :data:`GYM_ENTRY_POINTS` are read from it)."""
GYM_ENTRY_POINTS = {env_id: entry for env_id, entry in GYM_ENVS.values()}
"""Every Gymnasium id of the package and its entry point (hrc.envs.register_envs registers them)."""


def register_gym_ids() -> None:
    """Register :data:`GYM_ENTRY_POINTS` with Gymnasium (a required dependency). Idempotent."""
    import gymnasium as gym

    for env_id, entry in GYM_ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry)


register_gym_ids()
