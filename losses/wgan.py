"""WGAN losses: the discriminator (Eq. 4, and the mixed Eq. 7) and the generator (Eq. 3).

The networks are TensorDictModules: the discriminator reads ``(image, label)`` and writes
``score``; the generator reads ``(noise, label)`` and writes ``generated``.  Every key, of the data
(real, generated and robot-written images, labels, noise) and of the networks' inputs and outputs
(``image``, ``score``), is a ``tensor_keys`` entry, renameable with ``set_keys``.  The Lipschitz
constraint WGAN needs is a gradient penalty by default (Gulrajani et al.; the paper names none) or
the original weight clipping (``clip_weights`` after each step).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys

LIPSCHITZ = ("gradient_penalty", "weight_clipping")


def _score(loss: LossModule, params: TensorDictParams, image: torch.Tensor, label) -> torch.Tensor:
    """D(image | label) under ``params``, through the discriminator's keys ``image``, ``label``, ``score``."""
    k = loss.tensor_keys
    td = TensorDict({}, batch_size=image.shape[:1])
    td.set(k.image, image)
    if label is not None:
        td.set(k.label, label)
    with params.to_module(loss.discriminator_network):
        return loss.discriminator_network(td).get(k.score)


class WGANDiscriminatorLoss(LossModule):
    """L_D = E[D(G(z))] - E[D(x)] (Eq. 4), or with ``mix_lambda`` = lambda and written images x^
    L_D = E[lambda D(G(z)) + (1 - lambda) D(x^)] - E[D(x)] (Eq. 7)."""

    @dataclass
    class _AcceptedKeys:
        """The data: ``real``, ``generated``, ``written`` (Eq. 7) images and their ``label``; the
        discriminator network's input ``image`` (and ``label``) and its output ``score``."""

        real: NestedKey = "real"
        generated: NestedKey = "generated"
        written: NestedKey = "written"
        label: NestedKey = "label"
        image: NestedKey = "image"
        score: NestedKey = "score"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    discriminator_network: TensorDictModule
    discriminator_network_params: TensorDictParams
    out_keys = ["loss_discriminator", "loss_gradient_penalty", "wasserstein", "score_real", "score_fake"]

    def __init__(
        self,
        discriminator_network: TensorDictModule,
        *,
        mix_lambda: float | None = None,
        lipschitz: str = "gradient_penalty",
        penalty_weight: float = 10.0,
        clip_value: float = 0.01,
        conditional: bool = True,
    ):
        if lipschitz not in LIPSCHITZ:
            raise ValueError(f"unknown Lipschitz constraint {lipschitz!r}; expected one of {LIPSCHITZ}")
        if mix_lambda is not None and not 0.0 <= mix_lambda <= 1.0:
            raise ValueError(f"mix_lambda must be in [0, 1], got {mix_lambda}")
        super().__init__()
        convert_without_target(self, discriminator_network, "discriminator_network")
        self.mix_lambda, self.lipschitz = mix_lambda, lipschitz
        self.penalty_weight, self.clip_value, self.conditional = penalty_weight, clip_value, conditional

    @property
    def in_keys(self):
        keys = [self.tensor_keys.real, self.tensor_keys.generated]
        if self.mix_lambda is not None:
            keys.append(self.tensor_keys.written)
        return keys + ([self.tensor_keys.label] if self.conditional else [])

    def _penalty(self, real, fake, label) -> torch.Tensor:
        eps = torch.rand(real.shape[0], *([1] * (real.dim() - 1)), device=real.device, dtype=real.dtype)
        mixed = (eps * real + (1 - eps) * fake).requires_grad_(True)
        score = _score(self, self.discriminator_network_params, mixed, label)
        (grad,) = torch.autograd.grad(score.sum(), mixed, create_graph=True)
        return ((grad.flatten(1).norm(dim=1) - 1.0) ** 2).mean()

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        k = self.tensor_keys
        label = tensordict.get(k.label) if self.conditional else None
        real = tensordict.get(k.real)
        generated = tensordict.get(k.generated).detach()  # the generator is not trained by this loss
        d = lambda x: _score(self, self.discriminator_network_params, x, label)  # noqa: E731
        s_real, s_gen = d(real).mean(), d(generated).mean()
        if self.mix_lambda is None:
            s_fake = s_gen
            fakes = [(1.0, generated)]
        else:
            written = tensordict.get(k.written).detach()
            s_fake = self.mix_lambda * s_gen + (1 - self.mix_lambda) * d(written).mean()
            fakes = [(self.mix_lambda, generated), (1 - self.mix_lambda, written)]
        out = {"loss_discriminator": s_fake - s_real}
        if self.lipschitz == "gradient_penalty":
            gp = sum(w * self._penalty(real, f, label) for w, f in fakes if w > 0)
            out["loss_gradient_penalty"] = self.penalty_weight * gp
        out.update(detached_metadata(wasserstein=s_real - s_fake, score_real=s_real, score_fake=s_fake))
        return TensorDict(out, batch_size=[])

    @torch.no_grad()
    def clip_weights(self) -> None:
        """The original WGAN constraint: call after each optimiser step when ``lipschitz='weight_clipping'``."""
        if self.lipschitz == "weight_clipping":
            for p in self.discriminator_network_params.values(True, True):
                p.data.clamp_(-self.clip_value, self.clip_value)


class WGANGeneratorLoss(LossModule):
    """L_G = E[-D(G(z))] (Eq. 3); gradients reach the generator only."""

    @dataclass
    class _AcceptedKeys:
        """The generator network's inputs ``noise`` and ``label`` and its output ``generated`` (also
        written back, detached, into the input TensorDict); the discriminator network's input
        ``image`` and output ``score``."""

        noise: NestedKey = "noise"
        label: NestedKey = "label"
        generated: NestedKey = "generated"
        image: NestedKey = "image"
        score: NestedKey = "score"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    generator_network: TensorDictModule
    generator_network_params: TensorDictParams
    discriminator_network: TensorDictModule
    discriminator_network_params: TensorDictParams
    out_keys = ["loss_generator", "score_generated"]

    def __init__(
        self, generator_network: TensorDictModule, discriminator_network: TensorDictModule, *, conditional: bool = True
    ):
        super().__init__()
        convert_without_target(self, generator_network, "generator_network")
        convert_without_target(self, discriminator_network, "discriminator_network")
        self.conditional = conditional

    @property
    def in_keys(self):
        return [self.tensor_keys.noise] + ([self.tensor_keys.label] if self.conditional else [])

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        k = self.tensor_keys
        label = tensordict.get(k.label) if self.conditional else None
        td = TensorDict({}, batch_size=tensordict.batch_size)
        td.set(k.noise, tensordict.get(k.noise))
        if label is not None:
            td.set(k.label, label)
        with self.generator_network_params.to_module(self.generator_network):
            generated = self.generator_network(td).get(k.generated)
        score = _score(self, self.discriminator_network_params.detach(), generated, label).mean()
        tensordict.set(k.generated, generated.detach())
        return TensorDict({"loss_generator": -score, **detached_metadata(score_generated=score)}, batch_size=[])
