"""The four networks of the paper (sections 3.2, 3.3), class-conditional by default.

Layer counts follow the paper: generator FC + 2 transposed convolutions (128 -> 1,024), discriminator
2 convolutions + 2 FC (1,024 -> 1, no sigmoid: WGAN), actor = the discriminator's two convolutions +
2 FC -> 3i sigmoid outputs, critic 5 FC on image + action.  Leaky ReLU everywhere but output layers.
The paper gives no widths; they are config values (conf/model/paper.yaml says why they were chosen).
Conditioning (a label embedding) lets one model write all six strokes; ``n_classes=0`` turns it off.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


def _embedding(n_classes: int, dim: int) -> nn.Module | None:
    return nn.Embedding(n_classes, dim) if n_classes > 0 and dim > 0 else None


def _with_label(x: torch.Tensor, label: torch.Tensor | None, embed: nn.Module | None) -> torch.Tensor:
    if embed is None:
        return x
    if label is None:
        raise ValueError("this network is class-conditional: pass the stroke class label")
    return torch.cat([x, embed(label.long().reshape(-1))], dim=-1)


class Generator(nn.Module):
    def __init__(self, noise_dim=128, channels=(64, 32), n_classes=6, embed_dim=16, slope=0.2, resolution=32):
        super().__init__()
        if resolution % 4:
            raise ValueError(f"resolution must be a multiple of 4 (two stride-2 layers), got {resolution}")
        self.noise_dim, self.base, self.c0 = noise_dim, resolution // 4, channels[0]
        self.embed = _embedding(n_classes, embed_dim)
        in_dim = noise_dim + (embed_dim if self.embed is not None else 0)
        self.fc = nn.Linear(in_dim, channels[0] * self.base * self.base)
        self.up1 = nn.ConvTranspose2d(channels[0], channels[1], 4, stride=2, padding=1)
        self.up2 = nn.ConvTranspose2d(channels[1], 1, 4, stride=2, padding=1)
        self.act = nn.LeakyReLU(slope)

    def forward(self, noise: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        h = self.act(self.fc(_with_label(noise, label, self.embed)))
        h = self.act(self.up1(h.view(-1, self.c0, self.base, self.base)))
        # reading: a sigmoid output, so generated states live in the [0, 1] range of the binary images
        return torch.sigmoid(self.up2(h))


class ConvTrunk(nn.Module):
    """The discriminator's two convolution layers, shared with the actor (section 3.3)."""

    def __init__(self, channels=(32, 64), slope=0.2, resolution=32, in_channels=1):
        super().__init__()
        # in_channels 2: a pair (state image, candidate image), for the conditional reward
        self.in_channels = in_channels
        self.conv1 = nn.Conv2d(in_channels, channels[0], 4, stride=2, padding=1)
        self.conv2 = nn.Conv2d(channels[0], channels[1], 4, stride=2, padding=1)
        self.act = nn.LeakyReLU(slope)
        self.out_features = channels[1] * (resolution // 4) ** 2

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.act(self.conv2(self.act(self.conv1(image)))).flatten(1)


class Discriminator(nn.Module):
    """D(x) of the paper; with ``paired=True``, D(s, x) judges a pair stacked as two channels
    (state image, written image), real pairs being (x, x) (the ``conditional_reward`` experiment)."""

    def __init__(
        self, channels=(32, 64), hidden=256, n_classes=6, embed_dim=16, slope=0.2, resolution=32, paired=False
    ):
        super().__init__()
        self.paired = paired
        self.trunk = ConvTrunk(channels, slope, resolution, in_channels=2 if paired else 1)
        self.embed = _embedding(n_classes, embed_dim)
        in_dim = self.trunk.out_features + (embed_dim if self.embed is not None else 0)
        self.fc1 = nn.Linear(in_dim, hidden)
        self.fc2 = nn.Linear(hidden, 1)
        self.act = nn.LeakyReLU(slope)

    def forward(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        h = _with_label(self.trunk(image), label, self.embed)
        return self.fc2(self.act(self.fc1(h)))  # no sigmoid: a WGAN critic score (Eq. 3, 4)


class Actor(nn.Module):
    """Stroke image -> 3i waypoint numbers in [0, 1], reading the discriminator's convolutions."""

    def __init__(
        self, trunk: ConvTrunk, action_dim=18, hidden=256, n_classes=6, embed_dim=16, slope=0.2, train_trunk=False
    ):
        super().__init__()
        self.trunk = trunk  # the same module object as the discriminator's: shared weights
        # reading: the paper shares the layers but does not say the actor trains them; by default it
        # only reads them (gradient stopped), so the actor cannot drag the discriminator's features
        self.train_trunk = train_trunk
        self.embed = _embedding(n_classes, embed_dim)
        in_dim = trunk.out_features + (embed_dim if self.embed is not None else 0)
        self.fc1 = nn.Linear(in_dim, hidden)
        self.fc2 = nn.Linear(hidden, action_dim)
        self.act = nn.LeakyReLU(slope)

    def own_trunk(self) -> None:
        """From now on a copy of the convolutions of its own: the discriminator's training no longer moves them
        (``actor_init``: a trained actor keeps the trunk it was trained with)."""
        self.trunk = copy.deepcopy(self.trunk)

    def logits(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        if self.trunk.in_channels == 2:  # a paired discriminator's trunk: show it the state as the pair (s, s)
            image = torch.cat([image, image], dim=1)
        h = self.trunk(image)
        if not self.train_trunk:
            h = h.detach()
        h = _with_label(h, label, self.embed)
        return self.fc2(self.act(self.fc1(h)))

    def forward(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        return torch.sigmoid(self.logits(image, label))


def pair(state: torch.Tensor, image: torch.Tensor) -> torch.Tensor:
    """(N, 1, H, W) x 2 -> (N, 2, H, W): the input of a paired discriminator."""
    return torch.cat([state, image], dim=1)


class PairedGenerator(nn.Module):
    """G(z) as the pair (G(z), G(z)), so the generator's loss asks the paired D to call it real."""

    def __init__(self, generator: Generator):
        super().__init__()
        self.generator = generator

    def forward(self, noise: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        g = self.generator(noise, label)
        return pair(g, g)


class CategoricalWaypointPolicy(nn.Module):
    """Chao et al.'s policy (section 4.4): the stroke image -> a categorical distribution per waypoint
    coordinate.  Each waypoint has ``sum(bins)`` outputs (400 + 400 + 4 = 804 by default, the paper's
    count; the split is a reading).  ``forward`` is the greedy policy (each coordinate's most likely
    bin, at the bin's centre in [0, 1]), so evaluation and write.py treat it like the paper's actor;
    ``logits`` feeds the policy-gradient loss and sampling."""

    def __init__(
        self,
        resolution=32,
        n_waypoints=6,
        bins=(400, 400, 4),
        channels=(32, 64),
        hidden=256,
        n_classes=6,
        embed_dim=16,
        slope=0.2,
    ):
        super().__init__()
        self.n_waypoints, self.bins = n_waypoints, tuple(int(b) for b in bins)
        self.trunk = ConvTrunk(channels, slope, resolution)  # its own: Chao's D is trained on written images only
        self.embed = _embedding(n_classes, embed_dim)
        in_dim = self.trunk.out_features + (embed_dim if self.embed is not None else 0)
        self.fc1 = nn.Linear(in_dim, hidden)
        self.fc2 = nn.Linear(hidden, n_waypoints * sum(self.bins))
        self.act = nn.LeakyReLU(slope)
        # each action coordinate's bin count, on the module's device: a tensor made from a list inside
        # a CUDA graph's capture would be a copy from the host, which capture refuses (not in the state dict)
        counts = torch.tensor(self.coordinate_bins, dtype=torch.float32)
        self.register_buffer("bin_counts", counts, persistent=False)

    @property
    def outputs_per_waypoint(self) -> int:
        return sum(self.bins)

    @property
    def coordinate_bins(self) -> list[int]:
        """Bins of each of the 3i action coordinates, in action order (x1, y1, z1, x2, ...)."""
        return list(self.bins) * self.n_waypoints

    def logits(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        h = _with_label(self.trunk(image), label, self.embed)
        return self.fc2(self.act(self.fc1(h)))  # (N, i * 804), coordinate after coordinate

    def split(self, logits: torch.Tensor) -> list[torch.Tensor]:
        return list(logits.split(self.coordinate_bins, dim=-1))

    def to_action(self, index: torch.Tensor) -> torch.Tensor:
        """Bin indices (N, 3i) -> action numbers in [0, 1] at the bins' centres."""
        return (index.float() + 0.5) / self.bin_counts

    def forward(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        index = torch.stack([c.argmax(-1) for c in self.split(self.logits(image, label))], dim=-1)
        return self.to_action(index)


class PolicyLogits(nn.Module):
    """The categorical policy's logits as a module of its own (what the policy-gradient loss calls)."""

    def __init__(self, policy: CategoricalWaypointPolicy):
        super().__init__()
        self.policy = policy

    def forward(self, image: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        return self.policy.logits(image, label)


class ActorWithLogits(nn.Module):
    """The actor, returning (action, pre-sigmoid logits): the logits let a loss keep it off saturation."""

    def __init__(self, actor: Actor):
        super().__init__()
        self.actor = actor

    def forward(self, image: torch.Tensor, label: torch.Tensor | None = None):
        logits = self.actor.logits(image, label)
        return torch.sigmoid(logits), logits


class Critic(nn.Module):
    """Five FC layers on (image 1,024 + action 18 [+ label]) -> predicted reward (no Bellman term)."""

    def __init__(self, image_dim=1024, action_dim=18, hidden=256, n_classes=6, embed_dim=16, slope=0.2, layers=5):
        super().__init__()
        if layers < 2:
            raise ValueError("the critic needs at least 2 layers")
        self.embed = _embedding(n_classes, embed_dim)
        dims = [image_dim + action_dim + (embed_dim if self.embed is not None else 0)] + [hidden] * (layers - 1)
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims[:-1], dims[1:]))
        self.out = nn.Linear(dims[-1], 1)
        self.act = nn.LeakyReLU(slope)

    def forward(self, image: torch.Tensor, action: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        h = _with_label(torch.cat([image.flatten(1), action], dim=-1), label, self.embed)
        for layer in self.hidden:
            h = self.act(layer(h))
        return self.out(h)


class StructuredCritic(nn.Module):
    """Not in the paper (``model.critic_arch``): the critic reads the image and the action through
    separate encoders before joining them, so 18 action numbers are not swamped by 1,024 pixels
    (``calligraphy.tools.diagnose critic-fit``: the paper's 5-FC critic explains about a third of the cosine reward's
    variance).  ``conv``: the image through a small convolution trunk of the critic's own;
    ``action_embedding``: one FC layer on the flat image.  The action always passes two FC layers."""

    def __init__(
        self,
        resolution=32,
        action_dim=18,
        hidden=256,
        n_classes=6,
        embed_dim=16,
        slope=0.2,
        layers=5,
        image="conv",
        channels=(32, 64),
    ):
        super().__init__()
        act = nn.LeakyReLU(slope)
        if image == "conv":
            trunk = ConvTrunk(channels, slope, resolution)
            self.image = nn.Sequential(trunk, nn.Linear(trunk.out_features, hidden), act)
        elif image == "flat":
            self.image = nn.Sequential(nn.Flatten(1), nn.Linear(resolution * resolution, hidden), act)
        else:
            raise ValueError(f"unknown critic image encoder {image!r}")
        self.action = nn.Sequential(nn.Linear(action_dim, hidden), act, nn.Linear(hidden, hidden), act)
        self.embed = _embedding(n_classes, embed_dim)
        dims = [2 * hidden + (embed_dim if self.embed is not None else 0)] + [hidden] * max(layers - 3, 1)
        head = []
        for a, b in zip(dims[:-1], dims[1:]):
            head += [nn.Linear(a, b), act]
        self.head = nn.Sequential(*head, nn.Linear(dims[-1], 1))

    def forward(self, image: torch.Tensor, action: torch.Tensor, label: torch.Tensor | None = None) -> torch.Tensor:
        if image.dim() == 2:
            side = int(round(image.shape[1] ** 0.5))
            image = image.view(-1, 1, side, side)
        h = _with_label(torch.cat([self.image(image), self.action(action)], dim=-1), label, self.embed)
        return self.head(h)
