"""Cross-floor traversal in the built-in simulator, from rendered depth to a registered stair.

For each seeded two-floor building (straight flights and flights with a half landing) the robot
walks on floor 0 from 3-6 m away to 1.5-3 m in front of the foot of the stairs while mapping
and turns once around (what exploration would have done), then hands control to
``CrossFloorPlanner``. Every frame is integrated into the map the planner names
(``command.floor_map``) with ground-truth stair masks from the simulator's instance channel (a
perfect stair detector), and a simple discrete controller follows the planner's waypoints. A
crossing succeeds when the planner reports NEW_FLOOR with a base height within the floor match
tolerance of the true floor 1 (the robot may still stand on the last steps; that is reported).
The reasoner answers from the simulator's ground truth (new floor when the robot is on floor 1,
else landing), so the numbers measure the geometry, not a VLM.

After a crossing the robot is sent back to floor 0 (``begin`` on the new floor with floor 0 not
explored): success means KNOWN_FLOOR with floor 0's archived map and the robot back within the
floor match tolerance of floor 0's height (it may stop on the first tread, within reach of the
stored egress).

Baseline in the same run: the ground-truth shortest walk from where the planner starts to
floor 1 (the simulator's walk graph), in 0.25 m forward steps, against the planner's steps.

Run: ``python benchmarks/bench_cross_floor_sim.py [n_seeds]``.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import time

import numpy as np

from zonda.geometry import wrap_angle, yaw_of
from zonda.maps import FloorMap
from zonda.sim import SimEnv, make_episodes
from zonda.topology import CrossFloorOutcome, CrossFloorPlanner
from zonda.types import Detections, DiscreteAction, Observation


def stair_detections(obs: Observation, stair_ids: list[int]) -> Detections:
    inst = obs.extras["instance_id"]
    masks = [inst == i for i in stair_ids]
    masks = [m for m in masks if m.sum() >= 20]
    if not masks:
        return Detections.empty(obs.shape)
    boxes = []
    for m in masks:
        rows, cols = np.nonzero(m)
        boxes.append([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1])
    return Detections(
        labels=("stairs",) * len(masks),
        scores=np.full(len(masks), 0.9),
        boxes_xyxy=np.array(boxes, dtype=float),
        masks=np.stack(masks),
    )


class TruthReasoner:
    """Answers from the simulator's floor index of the last frame."""

    def classify(self, panorama):
        return "new_floor" if int(panorama[-1].extras["floor_index"]) == 1 else "landing"


def action_toward(pose: np.ndarray, waypoints: np.ndarray) -> DiscreteAction:
    """Turn toward a look-ahead waypoint until within 15 degrees, then move forward."""
    xy = pose[:2, 3]
    d = np.linalg.norm(waypoints[:, :2] - xy, axis=1)
    d3 = np.linalg.norm(waypoints[:, :3] - pose[:3, 3], axis=1)
    k = int(np.argmin(d3))  # waypoints before the nearest one (in 3D) are behind the robot
    ahead = k + np.flatnonzero(d[k:] >= 0.4)
    target = waypoints[ahead[0] if ahead.size else -1, :2]
    err = float(wrap_angle(math.atan2(target[1] - xy[1], target[0] - xy[0]) - yaw_of(pose)))
    if abs(err) > math.radians(15.0):
        return DiscreteAction.TURN_LEFT if err > 0 else DiscreteAction.TURN_RIGHT
    return DiscreteAction.MOVE_FORWARD


def foot_of_stairs(env: SimEnv) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) of the middle of the first tread of the stairs leaving floor 0, and the unit
    direction up the first flight (from the first tread toward the second)."""
    b = env.building
    stairs = next(s for s in b.stairs if s.lower_floor == 0)
    x0, y0, x1, y1 = stairs.box_xy
    z0 = b.floor_z_m[0]
    rise = (b.floor_z_m[1] - z0) / 18.0
    xy = b.grid.cell_to_world(np.argwhere(np.ones(b.grid.shape, dtype=bool)))
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    g = b.ground_z[0].ravel()
    first = inside & (np.abs(g - z0 - rise) < rise / 3)
    second = inside & (np.abs(g - z0 - 2 * rise) < rise / 3)
    foot = xy[first].mean(axis=0)
    axis = xy[second].mean(axis=0) - foot
    return foot, axis / np.linalg.norm(axis)


def approach(env: SimEnv, ep, rng: np.random.Generator):
    """Exploration brought the robot here: the episode starts on a floor-0 node 3-6 m (walking)
    from a place 1.5-3 m in front of the foot of the stairs (within 45 degrees of the flight's
    axis, the one of a few that sees most stair pixels); the returned node path walks it there."""
    env.reset(ep)
    scene = env.scene
    graph = scene.graph
    z0 = env.building.floor_z_m[0]
    foot, axis = foot_of_stairs(env)
    nodes = graph.node_xyz
    on0 = (scene.node_floor == 0) & (np.abs(nodes[:, 2] - z0) < 0.01)
    to_foot = foot[None, :] - nodes[:, :2]
    d_foot = np.linalg.norm(to_foot, axis=1)
    facing = (to_foot @ axis) > np.cos(np.radians(45.0)) * np.maximum(d_foot, 1e-9)
    near = np.flatnonzero(on0 & (d_foot >= 1.5) & (d_foot <= 3.0) & facing)
    # Of a few such places, the one that sees most of the stairs when facing their foot (the
    # stairwell's walls hide them from most sides).
    ids = [s.instance_id for s in env.building.stairs]
    best, best_px = int(near[0]), -1
    for node in rng.permutation(near)[:8]:
        q = nodes[node]
        yaw = math.atan2(foot[1] - q[1], foot[0] - q[0])
        probe = dataclasses.replace(
            ep, start_xy=(float(q[0]), float(q[1])), start_yaw_rad=yaw, start_floor=0
        )
        px = int(np.isin(env.reset(probe).extras["instance_id"], ids).sum())
        if px > best_px:
            best, best_px = int(node), px
    goals = np.array([best])
    dist = graph.distances_from(goals)
    ok = np.flatnonzero(on0 & (dist >= 3.0) & (dist <= 6.0))
    start = int(rng.choice(ok))
    path = graph.shortest_path(start, goals)
    p = nodes[start]
    nxt = nodes[path[min(3, len(path) - 1)]]
    yaw = math.atan2(nxt[1] - p[1], nxt[0] - p[0])
    ep = dataclasses.replace(
        ep, start_xy=(float(p[0]), float(p[1])), start_yaw_rad=yaw, start_floor=0
    )
    return ep, nodes[path], foot


def shortest_steps(env: SimEnv, xyz: np.ndarray, target_floor: int) -> float:
    """Ground-truth walk from ``xyz`` to the nearest node of ``target_floor``, in 0.25 m steps."""
    scene = env.scene
    start = scene.graph.node_at(xyz)
    dist = scene.graph.distances_from([start])
    on = (scene.node_floor == target_floor) & np.isfinite(dist)
    return float(dist[on].min() / 0.25) if on.any() else float("nan")


def run_episode(seed: int, kind: str) -> dict:
    env = SimEnv()
    ep = make_episodes("static", 1, seed=seed, floors=(2,), stair_kind=kind)[0]
    rng = np.random.default_rng(seed)
    ep, walk, foot = approach(env, ep, rng)
    obs = env.reset(ep)
    stair_ids = [s.instance_id for s in env.building.stairs]

    def new_map(base: float, pose: np.ndarray) -> FloorMap:
        return FloorMap.create(pose[:2, 3], base)

    fmap = new_map(float(obs.base2world[2, 3]), obs.base2world)
    t_map = 0.0
    t_plan = 0.0

    def integrate(target: FloorMap, frame: Observation) -> None:
        nonlocal t_map
        t0 = time.perf_counter()
        target.integrate(frame, stair_detections(frame, stair_ids), None)
        t_map += time.perf_counter() - t0

    integrate(fmap, obs)
    for _ in range(60):  # walk to the stairs (what exploration did), mapping every frame
        if np.hypot(*(obs.base2world[:2, 3] - walk[-1, :2])) < 0.3:
            break
        obs, _ = env.step(action_toward(obs.base2world, walk))
        integrate(fmap, obs)
    while abs(
        wrap_angle(
            math.atan2(foot[1] - obs.base2world[1, 3], foot[0] - obs.base2world[0, 3])
            - yaw_of(obs.base2world)
        )
    ) > math.radians(20):  # face the stairs
        obs, _ = env.step(DiscreteAction.TURN_LEFT)
        integrate(fmap, obs)
    planner = CrossFloorPlanner(reasoner=TruthReasoner(), new_map=new_map)
    best_steps = shortest_steps(env, obs.base2world[:3, 3], 1)
    t0 = time.perf_counter()
    cmd = planner.begin(fmap, obs.base2world, {0})
    t_plan += time.perf_counter() - t0
    steps = 0

    def drive(cmd, budget: int):
        nonlocal obs, t_plan
        n = 0
        while not cmd.done and n < budget:
            if cmd.kind == "turn":
                action = DiscreteAction.TURN_LEFT if cmd.turn_rad > 0 else DiscreteAction.TURN_RIGHT
            else:
                action = action_toward(obs.base2world, cmd.waypoints_world)
            obs, info = env.step(action)
            n += 1
            if action is DiscreteAction.MOVE_FORWARD and info.moved_m < 0.05:
                obs, info = env.step(DiscreteAction.TURN_LEFT)  # bumped: a crude stuck recovery
                n += 1
            integrate(cmd.floor_map, obs)
            t0 = time.perf_counter()
            cmd = planner.step(obs, obs.base2world)
            t_plan += time.perf_counter() - t0
        return cmd, n

    cmd, steps = drive(cmd, 400)
    true_floor = int(obs.extras["floor_index"])
    z_true = env.building.floor_z_m[1]
    ok = (
        cmd.outcome is CrossFloorOutcome.NEW_FLOOR
        and abs((cmd.base_height_m or 0.0) - z_true) < planner.floors.floor_match_tolerance_m
    )
    back_ok, back_steps = False, 0
    if ok:  # go back to floor 0 along the stored edge
        home = planner.graph.floor_map(0)
        back, back_steps = drive(planner.begin(cmd.floor_map, obs.base2world, {1}), 300)
        back_ok = (
            back.outcome is CrossFloorOutcome.KNOWN_FLOOR
            and back.floor_map is home
            and abs(float(obs.base2world[2, 3]) - env.building.floor_z_m[0])
            < planner.floors.floor_match_tolerance_m
        )
    return {
        "seed": seed,
        "kind": kind,
        "success": ok,
        "outcome": None if cmd.outcome is None else cmd.outcome.name,
        "reason": cmd.reason,
        "steps": steps,
        "true_floor": true_floor,
        "base_err": abs((cmd.base_height_m or 0.0) - z_true) if ok else None,
        "on_floor": true_floor == 1,
        "edges": len(planner.graph.edges),
        "shortest_steps": best_steps,
        "base": None if cmd.base_height_m is None else round(cmd.base_height_m, 3),
        "plan_ms": 1e3 * t_plan / max(steps + back_steps, 1),
        "map_ms": 1e3 * t_map / max(steps + back_steps, 1),
        "back_ok": back_ok,
        "back_steps": back_steps,
    }


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    rows = []
    for kind in ("straight", "landing"):
        for seed in range(n):
            r = run_episode(seed, kind)
            rows.append(r)
            print(
                f"{kind:8s} seed {seed}: {r['outcome']} ({r['reason']}), base "
                f"{r['base']}, {r['steps']} steps, "
                f"true floor {r['true_floor']}, planner {r['plan_ms']:.1f} ms/step, "
                f"mapping {r['map_ms']:.1f} ms/frame"
            )
    for kind in ("straight", "landing"):
        sel = [r for r in rows if r["kind"] == kind]
        wins = [r for r in sel if r["success"]]
        errs = [r["base_err"] for r in wins]
        ratio = [r["steps"] / r["shortest_steps"] for r in wins if r["shortest_steps"] > 0]
        on = sum(r["on_floor"] for r in wins)
        backs = [r for r in wins if r["back_ok"]]
        print(
            f"{kind}: success {len(wins)}/{len(sel)} ({on} standing on floor 1, the rest on "
            f"its top steps), median steps "
            f"{statistics.median([r['steps'] for r in wins]) if wins else float('nan')}, "
            f"median |base height error| "
            f"{statistics.median(errs) if errs else float('nan'):.3f} m, median steps / "
            f"shortest walk {statistics.median(ratio) if ratio else float('nan'):.2f}x; back to "
            f"floor 0 along the stored edge {len(backs)}/{len(wins)}, median "
            f"{statistics.median(r['back_steps'] for r in backs) if backs else float('nan')} steps"
        )
    moved = [r for r in rows if r["steps"] > 0] or rows
    plan = statistics.median(r["plan_ms"] for r in moved)
    mapping = statistics.median(r["map_ms"] for r in moved)
    print(
        f"planner {plan:.1f} ms/step vs FloorMap.integrate {mapping:.1f} ms/frame "
        f"(ratio {plan / mapping:.2f}x)"
    )


if __name__ == "__main__":
    main()
