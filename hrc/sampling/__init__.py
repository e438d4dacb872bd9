"""Intervention sampling: the plans (:mod:`hrc.sampling.plans`, what each trajectory achieves before
its Δ random steps) and the one sampler that runs them on a batched world
(:mod:`hrc.sampling.sampler`), for the engine's policies and for ``hrc discover``'s controllers."""
