"""The critic's replay buffer as a fixed ring of tensors on the run's device.

Written and read with index tensors that the host computes (the cursor is a host integer, the
sample indices come from the run's data generator), so a write and a read are two indexing
operations with no host decision in them: a CUDA graph can hold them (``calligraphy.learn.ac_update``).
TorchRL's ``TensorDictReplayBuffer`` keeps its cursor and length in Python, which a replayed graph
would never advance; its checkpoints load here (``load_state_dict``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase


class ReplayRing:
    def __init__(self, size: int, keys: list, device: torch.device):
        """``keys``: what a row keeps (the first write fixes their shapes and dtypes, as TorchRL's lazy storage)."""
        if size < 1:
            raise ValueError(f"algorithm.replay_buffer.size must be at least 1, got {size}")
        self.size, self.keys, self.device = int(size), list(keys), device
        self.storage: TensorDictBase | None = None
        self.count = 0  # rows ever written; the ring holds the last min(count, size)

    def _allocate(self, rows: TensorDictBase) -> None:
        self.storage = rows[:1].select(*self.keys).detach().expand(self.size).clone().zero_().to(self.device)

    def __len__(self) -> int:
        return min(self.count, self.size)

    def __getitem__(self, index) -> TensorDictBase:
        if self.storage is None:
            raise IndexError("the replay buffer is empty")
        return self.storage[: len(self)][index]

    def plan(self, batch: int, steps: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """The slots this iteration's ``batch`` rows go to and ``steps`` batches of rows to read after
        that write (uniform, with replacement, over what the ring then holds); advances the cursor."""
        slots = (self.count + torch.arange(batch)) % self.size
        self.count += batch
        return slots, torch.randint(len(self), (steps, batch), generator=generator)

    def write(self, slots: torch.Tensor, rows: TensorDictBase) -> None:
        if self.storage is None:  # the first write, always uncaptured (a CUDA graph is captured after warm-up calls)
            self._allocate(rows)
        self.storage[slots] = rows.select(*self.keys).detach()

    def read(self, index: torch.Tensor) -> TensorDictBase:
        return self.storage[index]

    def state_dict(self) -> dict:
        # the rows written so far, copied out of the ring: a view would make torch.save write the whole
        # preallocated ring (50,000 rows for learner=stable) however few rows it holds
        return {"storage": None if self.storage is None else self[:].clone().cpu(), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        if "_storage" in state:  # a checkpoint written with TorchRL's TensorDictReplayBuffer (flat "next.reward" keys)
            storage, writer = state["_storage"], state["_writer"]
            flat = {k: v for k, v in storage["_storage"].items() if isinstance(v, torch.Tensor)}
            n = int(storage["_len"])
            rows = TensorDict(flat, batch_size=[len(next(iter(flat.values())))]).unflatten_keys(".")[:n]
            count = int(writer.get("_write_count", n))
        else:
            rows, count = state["storage"], int(state["count"])
        if rows is None:
            return
        n = len(rows)
        if n > self.size:
            raise ValueError(
                f"the checkpoint's replay buffer holds {n} rows, more than algorithm.replay_buffer.size={self.size}"
            )
        rows = rows.select(*self.keys).to(self.device)
        if self.storage is None:
            self._allocate(rows)
        self.storage[:n] = rows
        self.count = count
