"""WGAN losses: the discriminator (Eq. 4, and the mixed Eq. 7) and the generator (Eq. 3).

The networks are TensorDictModules: the discriminator reads ``("image", "label")`` and writes
``"score"``; the generator reads ``("noise", "label")`` and writes ``"generated"``.  The keys of the
*data* (real images, generated images, robot-written images, labels) are renameable with
``set_keys``.  The Lipschitz constraint WGAN needs is a gradient penalty by default (Gulrajani et
al.; the paper names none) or the original weight clipping (``clip_weights`` after each step).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from .utils import detached_metadata

LIPSCHITZ = ("gradient_penalty", "weight_clipping")


def _score(module: TensorDictModule, params: TensorDictParams, image: torch.Tensor, label) -> torch.Tensor:
    td = TensorDict({"image": image}, batch_size=image.shape[:1])
    if label is not None:
        td["label"] = label
    with params.to_module(module):
        return module(td)["score"]


class WGANDiscriminatorLoss(LossModule):
    """L_D = E[D(G(z))] - E[D(x)] (Eq. 4), or with ``mix_lambda`` = lambda and written images x^
    L_D = E[lambda D(G(z)) + (1 - lambda) D(x^)] - E[D(x)] (Eq. 7)."""

    @dataclass
    class _AcceptedKeys:
        real: NestedKey = "real"
        generated: NestedKey = "generated"
        written: NestedKey = "written"
        label: NestedKey = "label"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    discriminator_network: TensorDictModule
    discriminator_network_params: TensorDictParams
    target_discriminator_network_params: TensorDictParams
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
        self.convert_to_functional(discriminator_network, "discriminator_network", create_target_params=False)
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
        score = _score(self.discriminator_network, self.discriminator_network_params, mixed, label)
        (grad,) = torch.autograd.grad(score.sum(), mixed, create_graph=True)
        return ((grad.flatten(1).norm(dim=1) - 1.0) ** 2).mean()

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        k = self.tensor_keys
        label = tensordict.get(k.label) if self.conditional else None
        real = tensordict.get(k.real)
        generated = tensordict.get(k.generated).detach()  # the generator is not trained by this loss
        d = lambda x: _score(self.discriminator_network, self.discriminator_network_params, x, label)  # noqa: E731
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
        noise: NestedKey = "noise"
        label: NestedKey = "label"
        generated: NestedKey = "generated"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    generator_network: TensorDictModule
    generator_network_params: TensorDictParams
    target_generator_network_params: TensorDictParams
    discriminator_network: TensorDictModule
    discriminator_network_params: TensorDictParams
    target_discriminator_network_params: TensorDictParams
    out_keys = ["loss_generator", "score_generated"]

    def __init__(self, generator_network: TensorDictModule, discriminator_network: TensorDictModule, *, conditional: bool = True):
        super().__init__()
        self.convert_to_functional(generator_network, "generator_network", create_target_params=False)
        self.convert_to_functional(discriminator_network, "discriminator_network", create_target_params=False)
        self.conditional = conditional

    @property
    def in_keys(self):
        return [self.tensor_keys.noise] + ([self.tensor_keys.label] if self.conditional else [])

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        k = self.tensor_keys
        label = tensordict.get(k.label) if self.conditional else None
        td = TensorDict({"noise": tensordict.get(k.noise)}, batch_size=tensordict.batch_size)
        if label is not None:
            td["label"] = label
        with self.generator_network_params.to_module(self.generator_network):
            generated = self.generator_network(td)["generated"]
        score = _score(self.discriminator_network, self.discriminator_network_params.detach(), generated, label).mean()
        tensordict.set(k.generated, generated.detach())
        return TensorDict({"loss_generator": -score, **detached_metadata(score_generated=score)}, batch_size=[])
