"""The ground-truth shortest-path follower solves episodes: the episodes are solvable with
discrete actions, doors are passable and both stair kinds are climbable."""

from __future__ import annotations

import pytest

from zonda.sim import ShortestPathFollower, SimEnv, make_episodes, score_episode


@pytest.mark.parametrize(("seed", "kind"), [(0, "straight"), (1, "landing")])
def test_follower_reaches_a_target_on_another_floor(seed, kind):
    eps = make_episodes("static", 4, seed=seed, floors=(2,), stair_kind=kind)
    ep = min((e for e in eps if e.cross_floor), key=lambda e: e.shortest_path_m)
    env = SimEnv()
    env.reset(ep)
    follower = ShortestPathFollower(env)
    while not env.done:
        env.step(follower.act())
    r = score_episode(env)
    assert r.success and r.stopped
    assert set(r.floors_visited) == {0, 1}
    assert 0.8 <= r.spl <= 1.0


def test_follower_arguments():
    from zonda.errors import InvalidInputError

    env = SimEnv()
    with pytest.raises(InvalidInputError, match="lookahead_m must be > 0"):
        ShortestPathFollower(env, lookahead_m=0.0)
    with pytest.raises(InvalidInputError, match="clearance_penalty must be >= 0"):
        ShortestPathFollower(env, clearance_penalty=-1.0)
