"""The colour code that lets the simulated embedder read images."""

from __future__ import annotations

import numpy as np

from zonda.sim import PALETTE, SimEnv, colour_lut, decode_colours, make_episodes
from zonda.sim._building import CLASSES, ROOM_TYPES


def test_palette_is_injective_and_covers_the_table():
    lut = colour_lut()
    assert lut.shape == (len(CLASSES), len(ROOM_TYPES) + 1, 3, 3)
    for ci in range(len(CLASSES)):
        for ri in range(len(ROOM_TYPES) + 1):
            for shade in (0, 1, 2):
                entry = PALETTE[tuple(int(v) for v in lut[ci, ri, shade])]
                assert entry[0] == ci
                if CLASSES[ci] in ("floor", "ceiling") and ri > 0:
                    assert entry[1] == ri - 1


def test_rendered_colours_decode_to_the_semantic_channel():
    env = SimEnv()
    obs = env.reset(make_episodes("static", 1, seed=3)[0])
    cls, _room, cnt = decode_colours(obs.rgb)
    sem = obs.extras["semantic"]
    expected = {c: int((sem == c).sum()) for c in np.unique(sem) if c >= 0}
    got: dict[int, int] = {}
    for c, n in zip(cls.tolist(), cnt.tolist(), strict=True):
        got[c] = got.get(c, 0) + n
    assert got == expected
