"""The policy artefact (calligraphy/nets/policy.py): written with every checkpoint, loaded without training's state."""

import shutil

import pytest
import torch

import calligraphy.data.from_config as from_config
import calligraphy.learn.factory as factory
from calligraphy.core.run_files import RunFolderError
from calligraphy.nets.policy import POLICY, load_run_policy
from calligraphy.run.folder import load_run


def test_policy_acts_as_the_trained_actor_without_building_training(tiny_run, monkeypatch):
    trainer, progress = load_run(tiny_run)
    images, labels = trainer.train_ds.images[:8], trainer.train_ds.labels[:8]
    expected = trainer.policy(images, labels)

    def refuse(*a, **k):
        raise AssertionError("loading a policy built a data set, an env or the optimisers")

    for module, name in (
        (from_config, "make_dataset"),
        (factory, "make_env"),
        (factory, "make_optimizers"),
        (factory, "make_replay_buffer"),
    ):
        monkeypatch.setattr(module, name, refuse)
    policy = load_run_policy(tiny_run)
    assert policy.classes == tuple(trainer.train_ds.classes) and policy.fingerprint == trainer.fingerprint
    assert (policy.gan_iteration, policy.ac_iteration) == (progress.gan_iteration, progress.ac_iteration)
    torch.testing.assert_close(policy(images, labels), expected, rtol=0, atol=0)


def test_run_folder_without_policy_file_reads_the_checkpoint(tiny_run, tmp_path):
    old = tmp_path / "old_run"
    shutil.copytree(tiny_run, old, ignore=shutil.ignore_patterns(".lock"))
    (old / POLICY).unlink()  # a run folder written before policy.pt existed
    images = torch.zeros(2, 1, 32, 32)
    torch.testing.assert_close(
        load_run_policy(old)(images, torch.zeros(2, dtype=torch.long)),
        load_run_policy(tiny_run)(images, torch.zeros(2, dtype=torch.long)),
    )


def test_unreadable_policy_file_is_named(tiny_run, tmp_path):
    bad = tmp_path / "bad_run"
    shutil.copytree(tiny_run, bad, ignore=shutil.ignore_patterns(".lock"))
    (bad / POLICY).write_bytes(b"not a policy")
    with pytest.raises(RunFolderError, match="policy.pt is corrupt or unreadable"):
        load_run_policy(bad)
