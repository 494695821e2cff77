"""One GAN pre-training iteration of Algorithm 1 (lines 2-10), written once.

``GANUpdate`` takes a TensorDict of the iteration's random draws (for each discriminator step the
real strokes' indices, G's noise and the mismatched negatives' picks; for each generator step the
labels and G's noise), drawn on the host from the run's generator in the order the eager loop drew
them, and does the rest on the device: the discriminator's steps (Eq. 4, with its Lipschitz
constraint), then the generator's (Eq. 3).  It returns one small vector of losses and flags, the
iteration's single host read-back.  As the actor-critic update (``calligraphy/learn/ac_update.py``), it runs
as it is on the CPU and as a CUDA graph on a GPU (``calligraphy/learn/capture.py``); the gradient penalty's
interpolation weights come from torch's generator on the run's device, as before.

The NaN guard reads the vector after the steps: a non-finite loss raises before anything is saved.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from calligraphy.learn.capture import CapturedUpdate, cuda_graph_mode

D_STATS = ("loss_discriminator", "loss_gradient_penalty", "wasserstein", "score_real", "score_fake")
G_STATS = ("loss_generator", "score_generated")


def unsupported(device: torch.device) -> str | None:
    """Why a GAN iteration on ``device`` cannot be a CUDA graph (None: it can)."""
    return None if device.type == "cuda" else "CUDA graphs need a CUDA device"


class GANUpdate:
    """Lines 2-10 of Algorithm 1 for ``trainer``'s generator, discriminator, their losses and optimisers."""

    def __init__(self, trainer, unsupported: str | None):
        """``unsupported``: why the update runs uncaptured (None: it is a CUDA graph)."""
        t = self.t = trainer
        g = t.cfg.algorithm.gan
        self.d_steps, self.g_steps = int(g.d_steps), int(g.g_steps)
        penalty = t.losses["discriminator"].lipschitz == "gradient_penalty"
        self.d_keys = tuple(k for k in D_STATS if penalty or k != "loss_gradient_penalty")  # the losses' own outputs
        self.g_keys = G_STATS
        self.run = CapturedUpdate(self.body, unsupported, t.device, cuda_graph_mode(t.cfg) == "true")

    @property
    def capture(self) -> bool:
        return self.run.capture

    @property
    def graph_note(self) -> str:
        """ "captured", or why the update runs uncaptured."""
        return self.run.graph_note

    # ---- the host's part: the random draws, in the eager order --------------------------------------
    def draws(self) -> TensorDict:
        t, s, dev = self.t, self.t.sampler, self.t.device
        d = {}
        for i in range(self.d_steps):
            idx = s.sample_index_host(t.batch)
            labels = s.labels_host[idx]
            d[f"d{i}"] = {"index": idx.to(dev), "label": labels.to(dev), **s.fake_draws(labels)}
        for j in range(self.g_steps):
            labels = s.labels_host[s.sample_index_host(t.batch)]
            d[f"g{j}"] = {"label": labels.to(dev), "z": s.noise_batch(t.batch)}
        return TensorDict(d, batch_size=[], device=dev)

    def __call__(self) -> dict[str, float]:
        """One iteration: draw, run (captured or not), read back."""
        out = self.run(self.draws())
        names = ("d_finite", "g_finite") + D_STATS + G_STATS
        return dict(zip(names, out["stats"].tolist()))

    # ---- the device's part ---------------------------------------------------------------------------
    def step(self, name: str, out: TensorDict) -> torch.Tensor:
        """Backward and the optimiser step of ``name`` (the gradients go back to None); is its loss finite?"""
        t = self.t
        loss = sum(v for k, v in out.items() if k.startswith("loss_"))
        loss.backward()
        t.opt[name].step()
        t.opt[name].zero_grad(set_to_none=True)
        if name == "discriminator":
            t.losses["discriminator"].clip_weights()
        return torch.isfinite(loss.detach())

    def body(self, td: TensorDict) -> TensorDict:
        t, s = self.t, self.t.sampler
        for name in ("discriminator", "generator"):
            t.opt[name].zero_grad(set_to_none=True)
        zero = torch.zeros((), device=t.device)
        finite = {
            "d_finite": torch.ones((), dtype=torch.bool, device=t.device),
            "g_finite": torch.ones((), dtype=torch.bool, device=t.device),
        }
        values = dict.fromkeys(D_STATS + G_STATS, zero)
        for i in range(self.d_steps):
            draw = td[f"d{i}"]
            labels = draw["label"]
            batch = TensorDict(
                {
                    "real": s.real_pairs(s.images[draw["index"]]),
                    "generated": s.fakes_from(labels, draw),
                    "label": labels,
                },
                batch_size=[t.batch],
            )
            out = t.losses["discriminator"](batch)
            finite["d_finite"] = finite["d_finite"] & self.step("discriminator", out)
            values.update({k: out[k].detach() for k in D_STATS if k in out.keys()})
        for j in range(self.g_steps):
            draw = td[f"g{j}"]
            out = t.losses["generator"](TensorDict({"noise": draw["z"], "label": draw["label"]}, batch_size=[t.batch]))
            finite["g_finite"] = finite["g_finite"] & self.step("generator", out)
            values.update({k: out[k].detach() for k in G_STATS})
        stats = [finite["d_finite"].float(), finite["g_finite"].float()] + [
            values[k].float().reshape(()) for k in D_STATS + G_STATS
        ]
        return TensorDict({"stats": torch.stack(stats)}, batch_size=[])
