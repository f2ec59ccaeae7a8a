"""
The radio channel between robots: the broadcasts that never reach a receiver.

The real swarm talked over WiFi (seed 000, sec. II); the paper reports no loss figure, and the
simulation's default is a lossless channel. With ``social.message_loss`` = ``p`` each broadcast
misses each receiver independently with probability ``p``. The draw is a function of the run's
seed, the receiver and the message (sender, kind, evaluation), not of a running stream, so a
receiver loses the same messages whatever order they arrive in: in the batch runner and in the
ROS graph alike.

May import numpy and :mod:`thymio_adapt.records`.
"""

from __future__ import annotations

import zlib

import numpy as np

from thymio_adapt.records import GenomeBroadcast

#: spawn-key tag of the loss draws (apart from the keys of running/seeding.py)
LOSS_KEY = 4_000_000


class MessageLoss:
    """Receiver ``receiver``'s losses in the run of seed ``seed`` (probability ``p`` each)."""

    def __init__(self, seed: int, receiver: int, p: float):
        if not 0.0 <= p < 1.0:
            raise ValueError(f"message loss must be in [0, 1), got {p}")
        self.seed, self.receiver, self.p = int(seed), int(receiver), float(p)
        #: broadcasts this receiver lost so far
        self.lost_count = 0

    def lost(self, msg) -> bool:
        """Tell whether ``msg`` never reaches this receiver (and count it if so)."""
        if self.p == 0.0:
            return False
        kind = 0 if isinstance(msg, GenomeBroadcast) else 1
        sender = zlib.crc32(str(msg.sender).encode("utf-8", "replace"))
        key = (LOSS_KEY, self.receiver, sender, kind, int(msg.evaluation) & 0xFFFFFFFF)
        draw = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=key)).random()
        if draw < self.p:
            self.lost_count += 1
            return True
        return False
