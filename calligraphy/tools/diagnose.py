"""``python -m calligraphy.tools.diagnose critic-fit | learning-probe | discriminator-labels``: can a critic
fit the reward it must regress, does the actor-critic learn, and does a run's discriminator tell the
stroke classes apart?  (``learning-probe`` and ``discriminator-labels`` are described at their functions.)

The actor-critic learns only as well as its critic predicts the reward from (state image, action).
This fits critics, offline, to the cosine reward (Eq. 11) of uniform random actions on data set
states, and prints the held-out R^2 of each: the paper's five-layer MLP on (image 1,024 + action 18)
and a variant that embeds the action (two layers) before joining it to the image, so 18 numbers
are not swamped by 1,024 pixels.  A diagnostic, not a test: it prints one JSON line per critic.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch
from torch import nn

from calligraphy.config.compose import compose_config
from calligraphy.core.cli import one_line_errors
from calligraphy.data import StrokeDataset
from calligraphy.data.from_config import make_dataset
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.registry import make_trainer
from calligraphy.nets.models import Critic, StructuredCritic
from calligraphy.run.folder import load_trainer
from envs import RobotWriter, WriterConfig
from envs.env import cosine_similarity, iou


def ActionEmbeddingCritic(image_dim=1024, action_dim=18, hidden=256, slope=0.2) -> nn.Module:
    """The image (flat, one layer) and the action (two layers) encoded apart, then three layers to the
    value: ``models.StructuredCritic`` with the flat image encoder (``model.critic_arch=action_embedding``),
    unconditional as the paper's critic here."""
    return StructuredCritic(
        int(round(image_dim**0.5)), action_dim, hidden, n_classes=0, slope=slope, layers=5, image="flat"
    )


def critic_fit(samples: int, held_out: int, steps: int, batch: int, seed: int) -> list[dict]:
    torch.manual_seed(seed)
    ds = StrokeDataset(split="train")
    writer = RobotWriter(WriterConfig(), seed=seed)
    n = samples + held_out
    state = ds.images[torch.randint(len(ds.images), (n,))].float()
    action = torch.rand(n, writer.config.action_size)
    with torch.no_grad():
        written = torch.cat([writer.write(c).image for c in action.split(2048)])
    reward = cosine_similarity(state, written)  # Eq. 11, the env's own reward
    test = slice(samples, n)
    critics = {
        "paper (5 FC on image + action)": lambda: Critic(1024, action.shape[1], 256, n_classes=0),
        "action embedding": lambda: ActionEmbeddingCritic(1024, action.shape[1]),
    }
    out = []
    for name, make in critics.items():
        net, start = make(), time.perf_counter()
        opt = torch.optim.Adam(net.parameters(), 1e-3)
        for _ in range(steps):
            b = torch.randint(samples, (batch,))
            loss = (net(state[b], action[b]) - reward[b]).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            err = (net(state[test], action[test]) - reward[test]).pow(2).mean()
        r2 = 1 - float(err / reward[test].var())
        out.append(
            {
                "critic": name,
                "held_out_r2": round(r2, 3),
                "steps": steps,
                "batch": batch,
                "train_samples": samples,
                "seconds": round(time.perf_counter() - start, 1),
            }
        )
    return out


def learning_probe(overrides: list[str], iterations: int, every: int, strokes: int = 300):
    """Yield one row every ``every`` actor-critic iterations (the first: the untrained actor): the
    deterministic actor's mean IoU and cosine on ``strokes`` fixed held-out test strokes, the share of
    its outputs within 0.02 of a bound (saturation), the ink it lays down, the reward and critic loss.
    GAN pre-training runs first where the method needs it; the terminal threshold is not applied."""
    cfg = compose_config(
        ["logger=none", "run.images_every=0", "run.checkpoint_every=0", "run.progress=false", *overrides]
    )
    trainer = make_trainer(cfg)
    progress = RunProgress()
    test = make_dataset(cfg.data, "test")
    pick = torch.randperm(len(test.images), generator=torch.Generator().manual_seed(0))[:strokes]
    images, labels = test.images[pick].float(), test.labels[pick]
    start = time.perf_counter()
    while trainer.needs_gan and progress.gan_iteration < int(cfg.algorithm.gan.pretrain_iterations):
        trainer.gan_iteration_step(progress)
        progress.gan_done()
    progress.start_actor_critic(trainer.nets["actor"].state_dict())

    def row(it: int) -> dict:
        action = trainer.policy(images, labels).cpu()
        written = trainer.write(action).cpu()
        return {
            "iteration": it,
            "iou": round(float(iou(images, written).mean()), 4),
            "cosine": round(float(cosine_similarity(images, written).mean()), 4),
            "saturated": round(float(((action < 0.02) | (action > 0.98)).float().mean()), 3),
            "ink": round(float(written.mean()), 3),
            "reward": round(progress.metrics.get("train/reward", float("nan")), 4),
            "critic_loss": round(progress.last_critic_loss, 5),
            "seconds": round(time.perf_counter() - start, 1),
        }

    yield row(0)
    for t in range(1, iterations + 1):
        trainer.ac_iteration_step(progress)
        progress.ac_done()
        if t % every == 0:
            yield row(t)


@torch.no_grad()
def discriminator_labels(run_dir, per_class: int = 300, device: str = "cpu") -> list[dict]:
    """A run's discriminator scores real training strokes of every class under each label.  The
    paper's reward D(written, label) asks the actor for a stroke of the shown class only as far as,
    under that label, D scores the class's own strokes above those of the other classes: one row per
    label, with the mean score of its own strokes and, per other class, how much higher (positive)
    or lower that class's strokes score under this label."""
    trainer = load_trainer(Path(run_dir), device)
    if trainer.paired or not trainer.uses_discriminator:
        raise ValueError(
            f"{run_dir}: discriminator-labels needs a run whose reward is the class-conditional D(written, label), not a paired or cosine reward"
        )
    D, ds = trainer.nets["discriminator"].eval(), trainer.train_ds
    names = [f"{k} {n}" for k, n in zip(ds.classes, ds.class_names)]  # "j 横", as in the reports
    images, labels = ds.images.float().to(trainer.device), ds.labels.to(trainer.device)
    strokes = [images[labels == c][:per_class] for c in range(len(names))]
    rows = []
    for k, name in enumerate(names):
        score = [float(D(x, torch.full((len(x),), k, device=trainer.device)).mean()) for x in strokes]
        diff = {names[c]: round(score[c] - score[k], 3) for c in range(len(names)) if c != k}
        rows.append(
            {
                "label": name,
                "strokes": len(strokes[k]),
                "own_strokes": round(score[k], 3),
                "other_minus_own": diff,
                "outscored_by": [c for c, d in diff.items() if d > 0],  # as printed, to 3 decimals
            }
        )
    return rows


@one_line_errors
def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m calligraphy.tools.diagnose", description=__doc__)
    sub = p.add_subparsers(dest="what", required=True)
    c = sub.add_parser("critic-fit", help="held-out R^2 of critics fitted to the cosine reward of random actions")
    c.add_argument("--samples", type=int, default=10000)
    c.add_argument("--held-out", type=int, default=2000)
    c.add_argument("--steps", type=int, default=3000)
    c.add_argument("--batch", type=int, default=64)
    c.add_argument("--seed", type=int, default=0)
    lp = sub.add_parser(
        "learning-probe", help="does the actor-critic learn? IoU/cosine on held-out strokes every K iterations"
    )
    lp.add_argument("--iterations", type=int, default=2000)
    lp.add_argument("--every", type=int, default=250)
    lp.add_argument("--strokes", type=int, default=300)
    lp.add_argument(
        "overrides",
        nargs="*",
        help="Hydra overrides, as for train.py (e.g. +experiment=ablation_cosine_ddpg learner=stable)",
    )
    dl = sub.add_parser("discriminator-labels", help="a run's D: under each label, real strokes of every class scored")
    dl.add_argument("run_dir")
    dl.add_argument("--per-class", type=int, default=300)
    dl.add_argument("--device", default="cpu")
    a = p.parse_args(argv)
    if a.what == "critic-fit":
        rows = critic_fit(a.samples, a.held_out, a.steps, a.batch, a.seed)
    elif a.what == "learning-probe":
        rows = learning_probe(a.overrides, a.iterations, a.every, a.strokes)
    else:
        rows = discriminator_labels(a.run_dir, a.per_class, a.device)
    for row in rows:
        print(json.dumps(row, ensure_ascii=False), flush=True)


if __name__ == "__main__":
    sys.exit(main())
