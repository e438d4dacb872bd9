"""SDI — Structure Discovery from Interventions (Ke, Bilaniuk, Goyal, Bauer, Larochelle,
Schölkopf, Mozer, Pal, Bengio 2019), the discovery method CDHRL used; HRC's baseline.

Model. Structural parameters γ (n × n): σ(γ_ji) is the belief that subgoal j is a parent
of i. Functional parameters: one small MLP per child i that predicts P(X_i(t+1) = 1) from
X(t) ⊙ M_i, where M is a graph sampled from the beliefs. The n MLPs are one batched
module (weights of shape (n, n, H)), so a forward pass for every child is two einsums.

Training alternates, for ``rounds`` rounds:

1. *functional phase* — ``functional_steps`` Adam steps on the negative log-likelihood of
   the data (the distinct configurations of the clean-row table weighted by their counts,
   or a count-proportional minibatch of them when there are more than ``batch``), each
   row with its own graph drawn from Bernoulli(σ(γ)) (a per-row draw is the
   low-variance version of SDI's per-batch draw);
2. *structural phase* — ``structural_steps`` steps on γ with the regret (REINFORCE)
   estimator: for K graphs M^k drawn from the beliefs and a minibatch, L_i^k is child i's
   log-likelihood (scaled from the minibatch to all clean rows, so that the softmax over
   graphs weighs them by the evidence of the whole data set) and ∂/∂γ_ji = Σ_k w_i^k (σ(γ_ji) − M^k_ji), w_i^k = softmax_k(L_i^k) (the
   gradient of −log E_M[exp L_i]), plus a sparsity penalty λ_s·σ(γ) and the DAG penalty
   λ_D·σ(γ_ij)σ(γ_ji) on two-cycles, applied with Adam.

Final edges: belief σ(γ_ji) > ½, restricted like SSD to sources in the intervened set;
the rows are the same clean rows with the child off (see :mod:`hrc.discovery.stats`), so
SDI and SSD see exactly the same data. Decision: the action root A enters through each
MLP's bias (the action is random and independent of X(t), so marginalising over it gives
the same P(X_{t+1} | X_t) that SSD models).

Determinism: every random draw (initialisation, minibatches, graphs) comes from a
``torch.Generator`` seeded with ``seed``; runs are reproducible on a given machine.
"""

from __future__ import annotations

import numpy as np
import torch

from hrc.discovery.base import ChildSelection, DiscoveryMethod
from hrc.discovery.stats import CleanTable

HIDDEN = 32
ROUNDS = 30
FUNCTIONAL_STEPS = 100
STRUCTURAL_STEPS = 10
GRAPHS_PER_STEP = 10          # K in the regret estimator
BATCH = 512                  # rows per step; tables with fewer distinct configurations are used whole
BIC_EDGE_WEIGHT = 0.5        # per-edge cost in the regret: ½·log N nats (as SSD's λ)
LR_FUNCTIONAL = 5e-3
LR_STRUCTURAL = 5e-2
SPARSITY = 0.05               # λ_s (SDI's sparsity regulariser, the scale of its published settings)
DAG_PENALTY = 0.5             # λ_D on σ(γ_ij)σ(γ_ji)
BELIEF_THRESHOLD = 0.5
LEAKY_SLOPE = 0.1


class _BatchedMLP(torch.nn.Module):
    def __init__(self, n: int, hidden: int, gen: torch.Generator):
        super().__init__()
        scale1 = 1.0 / np.sqrt(max(n, 1))
        self.w1 = torch.nn.Parameter(torch.randn(n, n, hidden, generator=gen) * scale1)   # (child, input, H)
        self.b1 = torch.nn.Parameter(torch.zeros(n, hidden))
        self.w2 = torch.nn.Parameter(torch.randn(n, hidden, generator=gen) / np.sqrt(hidden))
        self.b2 = torch.nn.Parameter(torch.zeros(n))

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """x (B, n), mask (B, n_child, n_in) per-row graphs -> logits (B, n_child)."""
        xm = (x[:, None, :] * mask).transpose(0, 1)                  # (child, B, input)
        h = torch.bmm(xm, self.w1).transpose(0, 1) + self.b1          # (B, child, H)
        h = torch.nn.functional.leaky_relu(h, LEAKY_SLOPE)
        return (h * self.w2).sum(-1) + self.b2


class SDI(DiscoveryMethod):
    """SDI baseline; ``seed`` fixes its torch generator."""

    name = "sdi"

    def __init__(self, seed: int = 0, rounds: int = ROUNDS, functional_steps: int = FUNCTIONAL_STEPS,
                 structural_steps: int = STRUCTURAL_STEPS, graphs_per_step: int = GRAPHS_PER_STEP,
                 batch: int = BATCH, hidden: int = HIDDEN, sparsity: float = SPARSITY,
                 dag_penalty: float = DAG_PENALTY, **kw):
        super().__init__(**kw)
        for label, v in (("rounds", rounds), ("functional_steps", functional_steps),
                         ("structural_steps", structural_steps), ("graphs_per_step", graphs_per_step),
                         ("batch", batch), ("hidden", hidden)):
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"SDI {label} must be a positive integer, got {v!r}")
        self.seed = int(seed)
        self.rounds, self.functional_steps, self.structural_steps = int(rounds), int(functional_steps), int(structural_steps)
        self.graphs_per_step, self.batch, self.hidden = int(graphs_per_step), int(batch), int(hidden)
        self.sparsity, self.dag_penalty = float(sparsity), float(dag_penalty)
        self._beliefs: np.ndarray | None = None

    def params(self) -> dict:
        return {**super().params(), "seed": self.seed, "rounds": self.rounds,
                "functional_steps": self.functional_steps, "structural_steps": self.structural_steps,
                "graphs_per_step": self.graphs_per_step, "batch": self.batch, "hidden": self.hidden,
                "sparsity": self.sparsity, "dag_penalty": self.dag_penalty, "belief_threshold": BELIEF_THRESHOLD}

    @property
    def beliefs(self) -> np.ndarray | None:
        """σ(γ) of the last fit, (n, n) with [j, i] the belief that j is a parent of i."""
        return self._beliefs

    # ------------------------------------------------------------------ training
    def prepare(self, table: CleanTable, data) -> None:
        # Decision: train single-threaded. The tensors are small; on this 2-core machine torch's
        # thread pool made each step ~100x slower under load (0.4 ms vs 39 ms measured).
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            self._train(table)
        finally:
            torch.set_num_threads(threads)

    def _train(self, table: CleanTable) -> None:
        n = table.n
        gen = torch.Generator().manual_seed(self.seed)
        if table.n_clean == 0:
            self._beliefs = np.zeros((n, n))
            return
        x = np.zeros((len(table.total), n), dtype=np.float32)
        if table.intervened:
            x[:, list(table.intervened)] = table.configs
        total = table.total.astype(np.float32)
        off = 1.0 - x                                      # child-off mask (persistence)
        p_on = np.where(off > 0, table.on / total[:, None], 0.0).astype(np.float32)
        xt = torch.from_numpy(x)
        pt = torch.from_numpy(p_on)
        mt = torch.from_numpy(off.astype(np.float32))
        n_rows = float(total.sum())
        row_w = torch.from_numpy(total / n_rows)
        model = _BatchedMLP(n, self.hidden, gen)
        gamma = torch.zeros(n, n, requires_grad=True)
        not_self = 1.0 - torch.eye(n)
        opt_f = torch.optim.Adam(model.parameters(), lr=LR_FUNCTIONAL)
        opt_s = torch.optim.Adam([gamma], lr=LR_STRUCTURAL)
        K = self.graphs_per_step
        full = len(total) <= self.batch
        # Decision: sparsity enters the regret as a per-edge cost in log-likelihood units
        # (the BIC weight ½·log N that SSD uses), so a graph must pay for each parent it adds;
        # the direct λ_s·σ(γ) term of SDI is kept on top.
        edge_cost = BIC_EDGE_WEIGHT * float(np.log(max(n_rows, 2.0)))

        def batch_rows():
            """All distinct configurations with count weights, or a count-proportional sample."""
            if full:
                return torch.arange(len(total)), row_w * n_rows
            rows = torch.multinomial(row_w, self.batch, replacement=True, generator=gen)
            return rows, torch.full((self.batch,), n_rows / self.batch)

        def row_nll(logits, rows):
            # expected NLL per real row: soft targets = activation frequency of the configuration
            ll = -(pt[rows] * torch.nn.functional.logsigmoid(logits)
                   + (1 - pt[rows]) * torch.nn.functional.logsigmoid(-logits))
            return ll * mt[rows]

        for _ in range(self.rounds):
            for _ in range(self.functional_steps):
                rows, wts = batch_rows()
                with torch.no_grad():
                    belief = torch.sigmoid(gamma) * not_self              # [j, i]
                    mask = (torch.rand(len(rows), n, n, generator=gen) < belief.T).float()   # [b, child, input]
                loss = (row_nll(model(xt[rows], mask), rows).sum(1) * wts).sum() / n_rows
                opt_f.zero_grad()
                loss.backward()
                opt_f.step()
            for _ in range(self.structural_steps):
                rows, wts = batch_rows()
                b = len(rows)
                with torch.no_grad():
                    belief = torch.sigmoid(gamma) * not_self
                    graphs = (torch.rand(K, n, n, generator=gen) < belief).float()  # [k, j, i]
                    masks = graphs.transpose(1, 2).repeat_interleave(b, dim=0)      # (K·b, child, input)
                    rr = rows.repeat(K)
                    nll = row_nll(model(xt[rr], masks), rr).reshape(K, b, n)
                    # weighted to stand for all clean rows: the full data's log-likelihood per child
                    ll = -(nll * wts[None, :, None]).sum(1) - edge_cost * graphs.sum(1)   # (K, n)
                    w = torch.softmax(ll, dim=0)                              # per child over graphs
                    regret = torch.einsum("ki,kji->ji", w, belief.unsqueeze(0) - graphs)
                    s = torch.sigmoid(gamma)
                    grad = regret + self.sparsity * s * (1 - s) + self.dag_penalty * s.T * s * (1 - s)
                    grad = grad * not_self
                opt_s.zero_grad()
                gamma.grad = grad
                opt_s.step()
        self._beliefs = (torch.sigmoid(gamma.detach()) * not_self).numpy().astype(np.float64)

    def select(self, table: CleanTable, child: int) -> ChildSelection:
        b = self._beliefs
        parents = tuple(j for j in table.candidates(child) if b[j, child] > BELIEF_THRESHOLD)
        return ChildSelection(parents, {j: float(b[j, child]) for j in parents})
