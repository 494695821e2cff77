"""Where a run's states and a discriminator's inputs come from, and the one host generator they draw from.

The training strokes (uniform, or one of each requested class), G(z), the states of Algorithm 1
(G(z) for the paper, data set strokes for the cosine ablation) and the discriminator's fakes (G(z),
with GAN-CLS's mismatched negatives where asked).  Every draw comes from ``rng``, a CPU generator
that the checkpoint saves, so a CPU run and a GPU run draw the same numbers and a resumed run draws
what the uninterrupted one would have.
"""

from __future__ import annotations

import torch

from calligraphy.nets.models import pair


class StateSampler:
    def __init__(
        self,
        images: torch.Tensor,
        labels: torch.Tensor,
        n_classes: int,
        generator: torch.nn.Module | None,
        *,
        state: str,
        paired: bool,
        class_mismatch_fraction: float,
        mismatch_fraction: float,
        seed: int,
        device: torch.device,
    ):
        """``generator``: G (None for a method without one); ``state``: "generator" or "dataset"."""
        self.device = device
        self.images, self.labels = images.to(device), labels.to(device)
        self.labels_host = labels.cpu()  # for draws that depend on the classes, made without a device read
        self.generator, self.from_dataset, self.paired = generator, state == "dataset", paired
        self.n_classes = int(n_classes)
        self.class_mismatch_fraction, self.mismatch_fraction = float(class_mismatch_fraction), float(mismatch_fraction)
        self.rng = torch.Generator(device="cpu").manual_seed(seed)

    # ---- the training strokes -----------------------------------------------------------------------
    def sample_index_host(self, n: int) -> torch.Tensor:
        return torch.randint(len(self.images), (n,), generator=self.rng)

    def sample_index(self, n: int) -> torch.Tensor:
        return self.sample_index_host(n).to(self.device)

    def sample_real(self, n: int):
        idx = self.sample_index(n)
        return self.images[idx], self.labels[idx]

    def index_of_class(self, labels: torch.Tensor) -> torch.Tensor:
        """The index (on the device) of a random training image of each requested class."""
        pick = torch.empty(len(labels), dtype=torch.long)
        wanted, have = labels.cpu(), self.labels_host
        for k in wanted.unique():
            pool, where = torch.nonzero(have == k).flatten(), wanted == k
            pick[where] = pool[torch.randint(len(pool), (int(where.sum()),), generator=self.rng)]
        return pick.to(self.device)

    def real_of_class(self, labels: torch.Tensor) -> torch.Tensor:
        """A random training image of each requested class."""
        return self.images[self.index_of_class(labels)]

    def sample_labels(self, n: int) -> torch.Tensor:
        # classes in the proportions of the training data, so every stroke type is trained
        return self.labels[self.sample_index(n)]

    # ---- G(z) ---------------------------------------------------------------------------------------
    def noise_batch(self, n: int) -> torch.Tensor:
        return torch.randn(n, self.generator.noise_dim, generator=self.rng).to(self.device)

    @torch.no_grad()
    def generate(self, labels: torch.Tensor) -> torch.Tensor:
        return self.generator(self.noise_batch(len(labels)), labels)

    # ---- Algorithm 1's states -----------------------------------------------------------------------
    @torch.no_grad()
    def states_for(self, labels: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """The method's states for these classes: data set images of them, or G(z) (z drawn from
        ``generator`` when given, so an evaluation does not depend on the training stream)."""
        if self.from_dataset:
            return self.real_of_class(labels)
        if generator is None:
            return self.generate(labels)
        z = torch.randn(len(labels), self.generator.noise_dim, generator=generator).to(self.device)
        return self.generator(z, labels)

    def states(self, n: int):
        """The states the actor learns from: G(z) (the paper) or data set images (cosine ablation)."""
        if self.from_dataset:
            return self.sample_real(n)
        labels = self.sample_labels(n)
        return self.generate(labels), labels

    # ---- the discriminator's inputs (Algorithm 1, lines 2-10) ----------------------------------------
    def fakes(self, labels: torch.Tensor) -> torch.Tensor:
        """The discriminator's "generated" side: G(z), or for the paired D the pairs (G(z), G(z)) and,
        for a fraction of the batch, mismatched real pairs (x, x') as in GAN-CLS (Reed et al. 2016), so D
        learns that the written image must match the state, not only look like a stroke."""
        return self.fakes_from(labels, self.fake_draws(labels))

    def fake_draws(self, labels: torch.Tensor) -> dict[str, torch.Tensor]:
        """``fakes``' random draws, made on the host in this order: G's noise, then the picks of the
        mismatched negatives (image indices on the device)."""
        d = {"z": self.noise_batch(len(labels))}
        if not self.paired:
            # not in the paper, off by default: a share of the fakes are real strokes of another class under
            # this label (GAN-CLS's mismatched negatives for a class label), so D(x, label) must check the
            # class, and the reward D(written, label) asks for a stroke of the class shown
            k = int(round(self.class_mismatch_fraction * len(labels)))
            if k and self.n_classes > 1:
                shift = torch.randint(1, self.n_classes, (k,), generator=self.rng)
                d["mismatch"] = self.index_of_class((labels[:k].cpu() + shift) % self.n_classes)
            return d
        k = int(round(self.mismatch_fraction * len(labels)))
        if k:
            d["state"] = self.index_of_class(labels[:k])
            d["other"] = self.sample_index(k)
        return d

    @torch.no_grad()
    def fakes_from(self, labels: torch.Tensor, d) -> torch.Tensor:
        """``fakes`` from its draws, on the device alone (no host read: a CUDA graph can hold it)."""
        g = self.generator(d["z"], labels)
        if not self.paired:
            if "mismatch" in d.keys():
                g = g.clone()
                g[: len(d["mismatch"])] = self.images[d["mismatch"]]
            return g
        fakes = pair(g, g)
        if "state" in d.keys():
            fakes[: len(d["state"])] = pair(self.images[d["state"]], self.images[d["other"]])
        return fakes

    def real_pairs(self, real: torch.Tensor) -> torch.Tensor:
        return pair(real, real) if self.paired else real
