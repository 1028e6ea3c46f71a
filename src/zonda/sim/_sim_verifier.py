"""A simulated VLM verifier whose errors depend on the views it is shown.

[`ViewVerifier`][zonda.sim.ViewVerifier] is the ``verifier_model="views"`` option of
[`PerceptionConfig`][zonda.sim.PerceptionConfig]; the default ``"bands"`` model is
[`SimVerifier`][zonda.sim.SimVerifier].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from zonda._typing import FloatArray
from zonda._validation import describe
from zonda.errors import InvalidInputError
from zonda.sim._building import LOOKALIKES
from zonda.sim._config import PerceptionConfig
from zonda.sim._perception import _hash_int, _label_of, view_instance_ids
from zonda.types import Verdict, View

__all__ = ["ViewVerifier", "view_clarity"]


def view_clarity(
    distance_m: Any,
    visible_share: Any,
    touches_edge: Any,
    config: PerceptionConfig | None = None,
) -> FloatArray:
    """How clearly each view shows its object, in [0, 1].

    ``clarity = f_dist(d) * visible_share * (view_edge_clarity if touches_edge else 1)`` with
    ``f_dist`` 1 up to ``view_clear_m`` and falling linearly to ``view_far_clarity`` at
    ``miss_far_m`` (constant beyond).

    Parameters
    ----------
    distance_m, visible_share, touches_edge : array-like of shape (V,)
        Per view: distance (m), visible share of the object in [0, 1], image-edge contact.
    config : PerceptionConfig, optional

    Returns
    -------
    numpy.ndarray of shape (V,)

    Examples
    --------
    >>> view_clarity([0.8, 3.0, 5.0], [1.0, 1.0, 0.5], [False, False, True]).round(3).tolist()
    [1.0, 0.65, 0.09]
    """
    c = config or PerceptionConfig()
    d = np.asarray(distance_m, dtype=np.float64)
    t = np.clip((d - c.view_clear_m) / max(c.miss_far_m - c.view_clear_m, 1e-9), 0.0, 1.0)
    f_dist = 1.0 - t * (1.0 - c.view_far_clarity)
    vis = np.clip(np.asarray(visible_share, dtype=np.float64), 0.0, 1.0)
    edge = np.where(np.asarray(touches_edge, dtype=bool), c.view_edge_clarity, 1.0)
    out: FloatArray = f_dist * vis * edge
    return out


class ViewVerifier:
    """A simulated VLM verifier whose errors come from the views it gets.

    What it models: the paper's reason for multi-view verification, a VLM that is fooled by a
    single far or partial view of a look-alike (a radio taken for a tv) and that tells them
    apart when one view shows the detail. Every view gets a clarity ``c`` in [0, 1]
    ([`view_clarity`][zonda.sim.view_clarity]): high for a close view of the whole object,
    lower with distance, with the share of the object that is visible (occlusion, the image
    border: the detector's ``extras["visible_share"]``, 1 when absent) and when the box touches
    the image edge. Then, from the simulator's ground truth (``extras["instance_id"]`` of the
    views):

    * the target (every view shows an object of the target class) is rejected with
      probability ``prod_i (r_c + (r_u - r_c) (1 - c_i))`` (``view_reject_clear`` 3 %,
      ``view_reject_unclear`` 40 %): one clear view is enough to see it;
    * a look-alike of the target is accepted with probability
      ``view_fool_max * prod_i (1 - view_reveal_max * c_i)`` (60 % and 90 %): each view
      independently may show the difference, so a near and a far view together catch more
      than either alone, and a single far view is the least reliable;
    * any other object is accepted with probability ``view_unrelated_accept`` (2 %).

    A far single view of a look-alike at 3 m (clarity 0.65) is accepted 25 % of the time, a
    near one (clarity 1) 6 %, the pair 2.5 %. Draws are sequential from a generator seeded by
    ``seed``.

    Parameters
    ----------
    env : SimEnv
        The environment (for the object table).
    config : PerceptionConfig, optional
    seed : int

    Examples
    --------
    >>> from zonda.sim import SimEnv, make_episodes
    >>> env = SimEnv(); _ = env.reset(make_episodes("static", 1, seed=0)[0])
    >>> tv = env.building.objects_of("tv")[0].instance_id
    >>> near = View(None, [0, 0, 9, 9], 0.1, 0.4, 0.8, np.eye(4), 0.0, 0.3,
    ...             extras={"instance_id": tv, "visible_share": 1.0})
    >>> ViewVerifier(env, seed=0).rates("tv", [near])
    (0.97, 0.0)
    """

    def __init__(self, env: Any, config: PerceptionConfig | None = None, seed: int = 0) -> None:
        self.env = env
        self.config = config or PerceptionConfig()
        self._rng = np.random.default_rng(_hash_int("verify-views", seed))
        self.calls = 0

    def _ids(self, views: Sequence[View]) -> list[int]:
        return view_instance_ids(views)

    def rates(self, target: str, views: Sequence[View]) -> tuple[float, float]:
        """(probability of accepting, of wrongly accepting) for these views, without drawing.

        The second number is 0 when the views show the target.

        Raises
        ------
        InvalidInputError
            As [`verify`][zonda.sim.ViewVerifier.verify].
        """
        if not isinstance(target, str):
            raise InvalidInputError(f"target must be a str, got {describe(target)}")
        if len(views) == 0:
            raise InvalidInputError("views must hold at least one View, got none")
        ids = self._ids(views)
        c = self.config
        clarity = view_clarity(
            [v.distance_m for v in views],
            [float(np.asarray(v.extras.get("visible_share", 1.0)).reshape(-1)[0]) for v in views],
            [v.touches_edge for v in views],
            c,
        )
        labels = [_label_of(self.env, i) for i in ids]
        if all(lab == target for lab in labels):
            reject = np.prod(
                c.view_reject_clear
                + (c.view_reject_unclear - c.view_reject_clear) * (1.0 - clarity)
            )
            return round(float(1.0 - reject), 12), 0.0
        if any(lab is not None and LOOKALIKES.get(lab) == target for lab in labels):
            accept = c.view_fool_max * float(np.prod(1.0 - c.view_reveal_max * clarity))
        else:
            accept = c.view_unrelated_accept
        return round(accept, 12), round(accept, 12)

    def verify(self, target: str, views: Sequence[View]) -> Verdict:
        """Decide whether ``views`` show an instance of ``target``.

        Raises
        ------
        InvalidInputError
            When ``target`` is not a string, ``views`` is empty or a view lacks
            ``extras["instance_id"]``.
        """
        p_accept, _wrong = self.rates(target, views)
        self.calls += 1
        u, conf = self._rng.random(), self._rng.uniform(0.7, 0.95)
        accepted = bool(u < p_accept)
        reason = f"{len(views)} view(s), accept chance {p_accept:.2f}: " + (
            f"a {target}" if accepted else f"no {target}"
        )
        return Verdict(accepted, float(conf if accepted else 1.0 - conf), reason)
