"""Simulated perception: the model protocols of `protocols`, with error models.

Each class implements one protocol exactly and reads only what the protocol hands it plus the
simulator's ground truth (instance ids in ``Observation.extras`` and ``View.extras``, the
building's object table). All error rates come from
[`PerceptionConfig`][zonda.sim.PerceptionConfig]; the
defaults were set before the agent was tuned and are not tuned to flatter it. Everything is
seeded.
"""

from __future__ import annotations

import hashlib
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from zonda._typing import FloatArray, UInt8Array
from zonda._validation import describe
from zonda.errors import InvalidInputError
from zonda.protocols import FloorClass, TargetVerifier
from zonda.sim._building import CLASSES, LOOKALIKES, ROOM_CONTENTS, ROOM_TYPES
from zonda.sim._config import PerceptionConfig
from zonda.sim._env import PEDESTRIAN_ID_BASE
from zonda.sim._palette import decode_colours
from zonda.types import Detections, Observation, Verdict, View

__all__ = [
    "SimDetector",
    "SimEmbedder",
    "SimFloorReasoner",
    "SimPerception",
    "SimRoomPrior",
    "SimVerifier",
    "sim_perception",
]

_STRUCTURE = {CLASSES.index(n) for n in ("floor", "wall", "ceiling")}


def _hash_int(*parts: Any) -> int:
    text = "\x1f".join(str(p) for p in parts).encode("utf-8")
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little")


def _label_of(env: Any, instance_id: int) -> str | None:
    if instance_id >= PEDESTRIAN_ID_BASE:
        return "person"
    if instance_id < 0:
        return None
    label: str | None = env.building.label_of(instance_id)
    return label


def _object_extent_m(env: Any, instance_id: int) -> tuple[float, float]:
    """(width, height) of an instance's front face, for the expected pixel area."""
    if instance_id >= PEDESTRIAN_ID_BASE:
        cfg = env.config
        return 2.0 * cfg.pedestrian_radius_m, cfg.pedestrian_height_m
    obj = env.building.instance(instance_id)
    if obj is None:  # stairs: as big as the view allows
        return 10.0, 10.0
    x0, y0, x1, y1 = obj.box_xy
    return max(x1 - x0, y1 - y0), obj.z_max_m - obj.z_min_m


class SimDetector:
    """A simulated open-vocabulary detector and segmenter.

    What it models: a detector that sees every object whose pixels are in the frame (masks are
    exact, from the ``instance_id`` channel) but misses objects with a probability that is
    ``miss_rate_near`` (20 %) up to 3 m and rises linearly to ``miss_rate_far`` (60 %) at 5 m,
    and more often when an object is occluded or cut by the image border (visible share below
    ``full_visibility`` of its expected area scales the detection probability down). Scores
    fall linearly with distance from ``score_max`` to ``score_min``, are halved for heavy
    occlusion and carry Gaussian noise. On 30 % of the frames in which a look-alike distractor
    ([`LOOKALIKES`][zonda.sim.LOOKALIKES], e.g. a radio for "tv") is visible, it also reports the
    distractor as the target class with a score uniform in 0.4-0.8. Tiny masks (below
    ``min_area_ratio`` of the image) are never reported. The randomness of a frame is a
    function of the seed, the episode, the step and the instance, so asking twice about the
    same frame gives the same answer, as a real detector would. Per-detection
    ``extras["instance_id"]`` carries the true instance id and ``extras["visible_share"]`` the
    visible share of the object in [0, 1] (ground truth for the simulated verifiers).

    Options of [`PerceptionConfig`][zonda.sim.PerceptionConfig] (all off by default):

    * ``mask_model="box"``: every mask is the filled bounding box of the object's pixels, as a
      detector without a segmenter returns (the Hugging Face adapters without SAM do); the
      mask then covers background and occluders too.
    * ``score_model="open_vocab"``: scores like a real open-vocabulary detector's, low and
      broad. A true detection scores a Beta variate with concentration
      ``open_vocab_concentration`` (20) and a mean falling linearly with distance from
      ``open_vocab_score_near`` (0.45) at 0.5 m to ``open_vocab_score_far`` (0.2) at
      ``miss_far_m``, scaled by ``0.5 + 0.5 * visibility``; a look-alike false positive scores
      a Beta variate of mean ``open_vocab_lookalike_score`` (0.3), so the two overlap. This is
      the range in which OWLv2 and Grounding DINO report objects in indoor frames (their usual
      cut-offs are 0.1 and 0.35: see the ``score_threshold`` and ``box_threshold`` defaults of
      `zonda.adapters.hf`), far below the 0.3-0.95 of the linear model.
    * ``wrong_class_rate``: per frame, an object whose look-alike partner
      ([`LOOKALIKES`][zonda.sim.LOOKALIKES], both ways: a radio for a tv and a tv for a radio)
      is among the asked labels is reported under the partner's label instead of its own, with
      the score and miss rate of a true detection; a confident wrong-class box, unlike the
      ``lookalike_rate`` false positives that come with their own lower scores.

    Parameters
    ----------
    env : SimEnv
        The environment (for the object table of the current building).
    config : PerceptionConfig, optional
    seed : int
        Seed of the error model.

    Examples
    --------
    >>> from zonda.sim import SimEnv, make_episodes
    >>> env = SimEnv(); obs = env.reset(make_episodes("static", 1, seed=0)[0])
    >>> d = SimDetector(env, seed=0).detect(obs, ["chair", "stairs", "person"])
    >>> set(d.labels) <= {"chair", "stairs", "person"}, len(d.extras["instance_id"]) == len(d)
    (True, True)
    """

    def __init__(self, env: Any, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.env = env
        self.config = config or PerceptionConfig()
        self.seed = int(seed)

    def _p_miss(self, d: float) -> float:
        c = self.config
        t = np.clip((d - c.miss_near_m) / (c.miss_far_m - c.miss_near_m), 0.0, 1.0)
        return float(c.miss_rate_near + t * (c.miss_rate_far - c.miss_rate_near))

    def detect(self, frame: Observation, labels: Sequence[str]) -> Detections:
        """Detect instances of ``labels`` in a simulator frame.

        Raises
        ------
        InvalidInputError
            When ``frame`` has no ``"instance_id"`` channel or ``labels`` is not a sequence of
            strings.
        """
        if isinstance(labels, str) or not all(isinstance(x, str) for x in labels):
            raise InvalidInputError(f"labels must be a sequence of str, got {describe(labels)}")
        if "instance_id" not in frame.extras:
            raise InvalidInputError(
                "SimDetector needs a simulator frame with extras['instance_id'], "
                f"got extras {sorted(frame.extras)}"
            )
        wanted = set(labels)
        c = self.config
        inst = np.asarray(frame.extras["instance_id"])
        h, w = inst.shape
        k = frame.intrinsics
        flat = inst.ravel()
        counts = np.bincount(flat[flat >= 0])
        ids = np.nonzero(counts)[0]
        ep = int(frame.extras.get("episode_seed", 0))
        step = int(frame.extras.get("step", 0))
        out_labels: list[str] = []
        scores: list[float] = []
        boxes: list[list[float]] = []
        masks: list[Any] = []
        visible: list[float] = []
        out_ids: list[int] = []
        for iid in ids.tolist():
            label = _label_of(self.env, iid)
            if label is None:
                continue
            as_target = LOOKALIKES.get(label)
            if label not in wanted and (as_target is None or as_target not in wanted):
                continue
            n_px = int(counts[iid])
            if n_px < c.min_area_ratio * h * w:
                continue
            mask = inst == iid
            d_vals = frame.depth[mask]
            d_vals = d_vals[d_vals > 0]
            if d_vals.size == 0:
                continue
            d = float(np.median(d_vals))
            width_m, height_m = _object_extent_m(self.env, iid)
            expected = min(width_m * height_m * k.fx * k.fy / (d * d), 0.25 * h * w)
            vis = min(1.0, n_px / max(expected, 1.0) / c.full_visibility)
            gen = np.random.default_rng(_hash_int(self.seed, ep, step, iid))
            rows = np.nonzero(mask.any(axis=1))[0]
            cols = np.nonzero(mask.any(axis=0))[0]
            box = [float(cols[0]), float(rows[0]), float(cols[-1]), float(rows[-1])]
            u_det, u_fp, noise, fp_score = gen.random(), gen.random(), gen.normal(), gen.random()
            u_wrong, u_beta = gen.random(), gen.random()
            if c.mask_model == "box":
                mask = np.zeros_like(mask)
                mask[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] = True
            said = label
            partner = _PARTNERS.get(label)
            if partner is not None and partner in wanted and u_wrong < c.wrong_class_rate:
                said = partner
            t = float(np.clip((d - 0.5) / (c.miss_far_m - 0.5), 0.0, 1.0))
            if said in wanted and u_det < (1.0 - self._p_miss(d)) * vis:
                out_labels.append(said)
                scores.append(self._score(t, vis, noise, u_beta))
                boxes.append(box)
                masks.append(mask)
                visible.append(vis)
                out_ids.append(iid)
            if as_target is not None and as_target in wanted and u_fp < c.lookalike_rate:
                out_labels.append(as_target)
                scores.append(self._lookalike_score(fp_score))
                boxes.append(box)
                masks.append(mask)
                visible.append(vis)
                out_ids.append(iid)
        if not out_labels:
            empty = Detections.empty((h, w))
            extras = {"instance_id": np.zeros(0, int), "visible_share": np.zeros(0)}
            return Detections((), empty.scores, empty.boxes_xyxy, empty.masks, extras)
        return Detections(
            tuple(out_labels),
            np.asarray(scores),
            np.asarray(boxes),
            np.stack(masks),
            {
                "instance_id": np.asarray(out_ids, dtype=np.int64),
                "visible_share": np.asarray(visible, dtype=np.float64),
            },
        )

    def _score(self, t: float, vis: float, noise: float, u: float) -> float:
        """Score of a detection at normalised distance ``t`` and visible share ``vis``."""
        c = self.config
        if c.score_model == "open_vocab":
            mean = c.open_vocab_score_near - t * (c.open_vocab_score_near - c.open_vocab_score_far)
            return _beta_quantile(mean * (0.5 + 0.5 * vis), c.open_vocab_concentration, u)
        s = c.score_max - t * (c.score_max - c.score_min)
        s *= 0.5 + 0.5 * vis
        s += c.score_noise_std * noise
        return float(np.clip(s, 0.01, 1.0))

    def _lookalike_score(self, u: float) -> float:
        """Score of a look-alike false positive from a uniform draw ``u``."""
        c = self.config
        if c.score_model == "open_vocab":
            return _beta_quantile(c.open_vocab_lookalike_score, c.open_vocab_concentration, u)
        lo, hi = c.lookalike_score
        return float(lo + (hi - lo) * u)


_PARTNERS: dict[str, str] = {**LOOKALIKES, **{v: k for k, v in LOOKALIKES.items()}}
"""Each look-alike pair in both directions (a radio for a tv and a tv for a radio)."""


def _beta_quantile(mean: float, concentration: float, u: float) -> float:
    """The ``u``-quantile of the Beta law with this mean and ``a + b``, kept in [0.01, 0.99]."""
    from scipy.special import betaincinv

    m = min(max(mean, 0.01), 0.99)
    return float(np.clip(betaincinv(m * concentration, (1.0 - m) * concentration, u), 0.01, 0.99))


def _word_vector(word: str, dim: int, seed: int) -> FloatArray:
    v = np.random.default_rng(_hash_int("word", seed, word)).standard_normal(dim)
    out: FloatArray = v / np.linalg.norm(v)
    return out


class SimEmbedder:
    """A simulated joint image-text embedder (CLIP-like).

    What it models: text vectors are fixed seeded random unit vectors per word, a text's vector
    the normalised sum of its words' vectors (so "living room" and "dining room" are similar).
    An image's vector mixes the vectors of what the image shows, read from the colours of the
    rendered RGB image (the simulator colours every surface by class and room type, see
    `_palette`): the room types of the visible floor and ceiling, weighted by
    their pixel shares, plus each visible object class weighted by ``embed_object_weight`` and
    by its pixel share (full weight from 2 % of the image), plus Gaussian noise of relative size
    ``embed_noise_std`` seeded by the image content. It sees only the RGB image.

    Parameters
    ----------
    config : PerceptionConfig, optional
    seed : int
        Seed of the word vectors.

    Examples
    --------
    >>> emb = SimEmbedder(seed=0)
    >>> t = emb.embed_texts(["bedroom", "bed"])
    >>> t.shape, bool(np.allclose(np.linalg.norm(t, axis=1), 1.0))
    ((2, 64), True)
    """

    def __init__(self, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.config = config or PerceptionConfig()
        self.seed = int(seed)
        self._cache: dict[str, FloatArray] = {}

    @property
    def dim(self) -> int:
        """Embedding dimension ``D``."""
        return self.config.embed_dim

    def _text(self, text: str) -> FloatArray:
        if text not in self._cache:
            words = text.lower().split() or [""]
            v = np.sum([_word_vector(wd, self.dim, self.seed) for wd in words], axis=0)
            self._cache[text] = v / np.linalg.norm(v)
        return self._cache[text]

    def embed_texts(self, texts: Sequence[str]) -> FloatArray:
        """Unit vectors, one row per text, shape (len(texts), D).

        Raises
        ------
        InvalidInputError
            When ``texts`` is not a sequence of strings.
        """
        if isinstance(texts, str) or not all(isinstance(t, str) for t in texts):
            raise InvalidInputError(f"texts must be a sequence of str, got {describe(texts)}")
        if len(texts) == 0:
            return np.zeros((0, self.dim))
        return np.stack([self._text(t) for t in texts])

    def embed_image(self, rgb: UInt8Array) -> FloatArray:
        """Unit vector (D,) of an (H, W, 3) uint8 image.

        Raises
        ------
        InvalidInputError
            When ``rgb`` is not an (H, W, 3) uint8 array.
        """
        img = np.asarray(rgb)
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
            raise InvalidInputError(f"rgb must be a uint8 array (H, W, 3), got {describe(img)}")
        c = self.config
        cls, room, cnt = decode_colours(img)
        total = float(img.shape[0] * img.shape[1])
        v = np.zeros(self.dim)
        room_share = np.zeros(len(ROOM_TYPES))
        for ci, ri, n in zip(cls.tolist(), room.tolist(), cnt.tolist(), strict=True):
            if ci in _STRUCTURE:
                if ri >= 0:
                    room_share[ri] += n
            else:
                weight = c.embed_object_weight * min(1.0, n / total / 0.02)
                v += weight * self._text(CLASSES[ci])
        if room_share.sum() > 0:
            share = room_share / room_share.sum()
            for ri in np.nonzero(share)[0].tolist():
                v += share[ri] * self._text(ROOM_TYPES[ri])
        gen = np.random.default_rng(_hash_int("image", self.seed, zlib.crc32(img.tobytes())))
        noise = gen.standard_normal(self.dim) / np.sqrt(self.dim)
        scale = max(float(np.linalg.norm(v)), 1.0)
        v = v + c.embed_noise_std * scale * noise
        out: FloatArray = v / np.linalg.norm(v)
        return out


class SimRoomPrior:
    """A simulated LLM room prior.

    What it models: an LLM whose common sense matches the simulator's own furnishing tables
    ([`ROOM_CONTENTS`][zonda.sim.ROOM_CONTENTS]): the room type with the largest expected count of
    the
    target. With probability ``room_prior_error_rate`` (default 0) it names another room type
    instead, drawn once per target (an LLM gives the same answer to the same prompt). Unknown
    targets get "living room".

    Parameters
    ----------
    config : PerceptionConfig, optional
    seed : int

    Examples
    --------
    >>> SimRoomPrior().likely_room("toilet")
    'bathroom'
    """

    def __init__(self, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.config = config or PerceptionConfig()
        self.seed = int(seed)

    def likely_room(self, target: str) -> str:
        """Name a room type for ``target``.

        Raises
        ------
        InvalidInputError
            When ``target`` is not a string.
        """
        if not isinstance(target, str):
            raise InvalidInputError(f"target must be a str, got {describe(target)}")
        best, best_n = "living room", 0.0
        for room, items in ROOM_CONTENTS.items():
            n = sum(p * (1 + m) / 2 for label, p, m in items if label == target)
            if n > best_n:
                best, best_n = room, n
        gen = np.random.default_rng(_hash_int("room", self.seed, target))
        if gen.random() < self.config.room_prior_error_rate:
            others = [r for r in ROOM_TYPES if r != best]
            return others[int(gen.integers(len(others)))]
        return best


def view_instance_ids(views: Sequence[View]) -> list[int]:
    """The simulator's instance id of each view (from ``extras["instance_id"]``).

    Raises
    ------
    InvalidInputError
        When a view lacks ``extras["instance_id"]``.
    """
    ids = []
    for i, v in enumerate(views):
        if "instance_id" not in v.extras:
            raise InvalidInputError(
                f"views[{i}].extras must hold the simulator's 'instance_id', "
                f"got {sorted(v.extras)}"
            )
        ids.append(int(np.asarray(v.extras["instance_id"]).reshape(-1)[0]))
    return ids


class SimVerifier:
    """A simulated VLM target verifier.

    What it models: a VLM that looks at one or more views and answers whether they show the
    target. The truth comes from ``views[i].extras["instance_id"]`` (the simulator's instance
    ids, carried from the detector): the views show the target when every view's instance is
    an object of the target class. A true target is rejected with probability
    ``verifier_false_reject`` (5 %). A wrong instance (e.g. a radio detected as "tv") is accepted
    with a probability that falls with view quality and view diversity: 40 % when all views are
    far (>= 1.5 m), 15 % when all are near, 5 % with a near and a far view together. Draws are
    sequential from the seeded generator.

    Parameters
    ----------
    env : SimEnv
    config : PerceptionConfig, optional
    seed : int

    Examples
    --------
    >>> from zonda.sim import SimEnv, make_episodes
    >>> from zonda.types import View
    >>> env = SimEnv(); _ = env.reset(make_episodes("static", 1, seed=0)[0])
    >>> tv = env.building.objects_of("tv")[0].instance_id
    >>> v = View(None, [0, 0, 9, 9], 0.1, 0.8, 1.0, np.eye(4), 0.0, 0.5,
    ...          extras={"instance_id": tv})
    >>> type(SimVerifier(env, seed=0).verify("tv", [v]).accepted)
    <class 'bool'>
    """

    def __init__(self, env: Any, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.env = env
        self.config = config or PerceptionConfig()
        self._rng = np.random.default_rng(_hash_int("verify", seed))
        self.calls = 0

    def verify(self, target: str, views: Sequence[View]) -> Verdict:
        """Decide whether ``views`` show an instance of ``target``.

        Raises
        ------
        InvalidInputError
            When ``views`` is empty or a view lacks ``extras["instance_id"]``.
        """
        if not isinstance(target, str):
            raise InvalidInputError(f"target must be a str, got {describe(target)}")
        if len(views) == 0:
            raise InvalidInputError("views must hold at least one View, got none")
        ids = view_instance_ids(views)
        self.calls += 1
        c = self.config
        truth = all(_label_of(self.env, i) == target for i in ids)
        near = any(v.distance_m < c.near_far_split_m for v in views)
        far = any(v.distance_m >= c.near_far_split_m for v in views)
        u, conf = self._rng.random(), self._rng.uniform(0.7, 0.95)
        if truth:
            accepted = u >= c.verifier_false_reject
        else:
            if near and far:
                rate = c.verifier_false_accept_near_far
            elif near:
                rate = c.verifier_false_accept_near
            else:
                rate = c.verifier_false_accept_far
            accepted = u < rate
        what = "near and far" if near and far else ("near" if near else "far")
        reason = f"{len(views)} {what} view(s): {'a' if accepted else 'no'} {target}"
        return Verdict(bool(accepted), float(conf if accepted else 1.0 - conf), reason)


class SimFloorReasoner:
    """A simulated VLM floor reasoner.

    What it models: a VLM that looks at the panorama taken after a climb and says whether the
    robot stands on a stair landing, on a new floor, or back on the floor it left. The truth is
    read from the frames' ground truth extras (``"region"``, ``"floor_index"``,
    ``"departure_floor_index"`` of the last frame): on steps or a landing -> ``"landing"``; on a
    floor other than the one left for the stairs -> ``"new_floor"``; else ``"same_floor"``. With
    probability ``floor_error_rate`` (10 %) it gives one of the two wrong answers instead.

    Parameters
    ----------
    config : PerceptionConfig, optional
    seed : int

    Examples
    --------
    >>> from zonda.sim import SimEnv, make_episodes
    >>> env = SimEnv(); obs = env.reset(make_episodes("static", 1, seed=0)[0])
    >>> exact = SimFloorReasoner(PerceptionConfig(floor_error_rate=0.0))
    >>> exact.classify([obs])
    'same_floor'
    """

    def __init__(self, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.config = config or PerceptionConfig()
        self._rng = np.random.default_rng(_hash_int("floor", seed))

    def classify(self, panorama: Sequence[Observation]) -> FloorClass:
        """Classify where the robot stands.

        Raises
        ------
        InvalidInputError
            When the panorama is empty or its frames lack the simulator's extras.
        """
        if len(panorama) == 0:
            raise InvalidInputError("panorama must hold at least one Observation, got none")
        last = panorama[-1]
        keys = ("region", "floor_index", "departure_floor_index")
        if any(k not in last.extras for k in keys):
            raise InvalidInputError(
                f"panorama frames must carry the simulator extras {keys}, got {sorted(last.extras)}"
            )
        region = int(last.extras["region"])
        floor = int(last.extras["floor_index"])
        left = int(last.extras["departure_floor_index"])
        answers: tuple[FloorClass, ...] = ("new_floor", "landing", "same_floor")
        truth: FloorClass
        if region != 0 or floor < 0:
            truth = "landing"
        elif floor != left:
            truth = "new_floor"
        else:
            truth = "same_floor"
        u, pick = self._rng.random(), int(self._rng.integers(2))
        if u < self.config.floor_error_rate:
            wrong = [a for a in answers if a != truth]
            return wrong[pick]
        return truth


@dataclass(frozen=True)
class SimPerception:
    """The five simulated models, ready to hand to an agent."""

    detector: SimDetector
    embedder: SimEmbedder
    room_prior: SimRoomPrior
    verifier: TargetVerifier
    floor_reasoner: SimFloorReasoner


def sim_perception(
    env: Any, config: PerceptionConfig | None = None, seed: int = 0
) -> SimPerception:
    """All simulated models for ``env`` with one configuration and seed.

    The verifier is a [`SimVerifier`][zonda.sim.SimVerifier], or a
    [`ViewVerifier`][zonda.sim.ViewVerifier] with ``verifier_model="views"``.

    Examples
    --------
    >>> from zonda.sim import SimEnv
    >>> from zonda.protocols import ObjectDetector, TargetVerifier
    >>> p = sim_perception(SimEnv(), seed=3)
    >>> isinstance(p.detector, ObjectDetector), isinstance(p.verifier, TargetVerifier)
    (True, True)
    """
    cfg = config or PerceptionConfig()
    verifier: TargetVerifier
    if cfg.verifier_model == "views":
        from zonda.sim._sim_verifier import ViewVerifier

        verifier = ViewVerifier(env, cfg, seed)
    else:
        verifier = SimVerifier(env, cfg, seed)
    return SimPerception(
        SimDetector(env, cfg, seed),
        SimEmbedder(cfg, seed),
        SimRoomPrior(cfg, seed),
        verifier,
        SimFloorReasoner(cfg, seed),
    )
