"""`Recorder`: what the agent believes at every step, as a rerun recording (``.rrd``).

The entity tree (see ``docs/guide/viewer.md``)::

    floor/<id>/maps                 transform: the crop of the grid the images show
    floor/<id>/maps/traversable     segmentation: unknown, free, obstacle
    floor/<id>/maps/semantic        the target's heat map (transparent where unobserved)
    floor/<id>/maps/objects         segmentation: the object map's bird's-eye labels
    floor/<id>/maps/confidence      the bird's-eye labels' confidences (0..255)
    floor/<id>/maps/dynamic         the inflated dynamic layer (people and their predictions)
    floor/<id>/objects              object instances, labelled "tv #3 (0.82)"
    floor/<id>/frontiers            frontier cells, coloured by block
    floor/<id>/frontiers/goals      frontier representatives with their semantic values
    floor/<id>/blocks               blocks at their medoids with their scores
    floor/<id>/goal, .../path       the navigation goal and the planned path
    floor/<id>/robot, .../trail     the robot's pose (an arrow) and its trail on this floor
    floor/<id>/mppi/rollouts        sampled MPPI rollouts (coloured by cost), .../mppi/chosen
    floor/<id>/people/tracks        tracks (confirmed and tentative)
    floor/<id>/people/predictions   each confirmed track's predicted positions
    floor/<id>/candidates           candidate instances, the current one named
    floor/<id>/stairs               recorded stair paths that leave or reach this floor
    floors                          the floor graph: floors and stair edges
    verification/verdict            each verdict; verification/views/<i>: the views sent
    camera, camera/rgb, camera/depth  the frame the agent saw
    events, agent/status            the agent's events and its mode, action and floor

Floor entities are in grid cells (one pixel per cell, +x right, +y up); everything is on the
``step`` timeline (the agent's step) and the ``sim_time`` timeline (the frame's time stamp).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from zonda._typing import FloatArray
from zonda._validation import describe
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, yaw_of
from zonda.types import DiscreteAction, Observation, VelocityCommand
from zonda.viz._layers import (
    TRAVERSABLE_CLASSES,
    MapWindow,
    cells_to_pixels,
    heat_rgba,
    normalized,
    traversable_classes,
    world_to_pixels,
)
from zonda.viz._rerun import log_camera, require_rerun
from zonda.viz._stream import FLUSH_STEPS, ChangeStream

__all__ = ["Recorder"]

_PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ],
    dtype=np.uint8,
)
_TRAV_COLOURS = ((0, 0, 0, 0), (235, 235, 235, 255), (60, 60, 60, 255))
_WHILE_THERE = ("robot", "goal", "path", "mppi", "people")
"""A floor's overlays that show the robot's present, cleared when it leaves the floor."""
_LEVELS = {"model_failure": "WARN", "stuck": "WARN", "pose_jump": "WARN"}


def _colours(index: Any) -> Any:
    return _PALETTE[np.asarray(index, dtype=np.int64) % len(_PALETTE)]


class Recorder:
    """Records an episode of a [`ZondaAgent`][zonda.agent.ZondaAgent] to a rerun ``.rrd`` file.

    Call `record` after every ``agent.step``; open the file with ``rerun FILE.rrd``. Everything
    is read through ``agent.state()`` and ``agent.navigator``; recording never changes what the
    agent does (it only asks the navigator to keep the MPPI rollouts it samples anyway).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (its folder is created; an existing file is replaced).
    map_every : int, keyword-only
        Log the map images and the trail every this many steps (and on a floor's first step);
        the other overlays are logged every step they change. 1 logs every step.
    camera_every : int, keyword-only
        Log the camera frame every this many steps; 0 never.
    max_rollouts : int, keyword-only
        MPPI rollouts drawn per step (spread over the cost ranks); 0 draws only the chosen one.
    name : str, optional, keyword-only
        The recording's name in the viewer (default: the file's stem).

    Raises
    ------
    InvalidInputError
        When ``path`` does not end in ``.rrd``, is a folder or cannot be created, or an option
        is out of range.
    ImportError
        When rerun-sdk (the ``viz`` extra) is not installed.

    Examples
    --------
    >>> with Recorder(path) as recorder:  # doctest: +SKIP
    ...     agent.reset("tv")
    ...     while not done:
    ...         action = agent.step(observation)
    ...         recorder.record(agent, observation, action)
    ...         observation, done = robot.act(action)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        map_every: int = 5,
        camera_every: int = 5,
        max_rollouts: int = 48,
        name: str | None = None,
    ) -> None:
        if not isinstance(path, str | os.PathLike):
            raise InvalidInputError(f"path must be a str or a path, got {describe(path)}")
        target = Path(path)
        if target.suffix != ".rrd":
            raise InvalidInputError(f"path must end in .rrd, got {str(target)!r}")
        if target.is_dir():
            raise InvalidInputError(f"path must be a file, got the folder {str(target)!r}")
        for option, value, low in (
            ("map_every", map_every, 1),
            ("camera_every", camera_every, 0),
            ("max_rollouts", max_rollouts, 0),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidInputError(f"{option} must be an integer >= {low}, got {value!r}")
        rr = require_rerun("zonda.viz.Recorder")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInputError(
                f"path must be in a folder that can be created, got {str(target)!r}: {exc}"
            ) from None
        self._rr: Any = rr
        self.path = target
        self.map_every = map_every
        self.camera_every = camera_every
        self.max_rollouts = max_rollouts
        self.steps = 0
        """Steps recorded so far."""
        self._rec: Any = rr.RecordingStream("zonda")
        self._rec.save(str(target))
        self._rec.send_recording_name(name if name is not None else target.stem)
        self._out = ChangeStream(self._rec, rr)
        self._last_step = -1
        self._events_seen = 0
        self._floors_logged: set[int] = set()
        self._floor: int | None = None
        self._windows: dict[int, MapWindow] = {}
        self._trails: dict[int, list[FloatArray]] = {}
        self._class_names: dict[int, int] = {}
        self._graph_key: tuple[int, int] = (-1, -1)
        self._verification: Any = None
        self._status = ""
        self._intrinsics: Any = None
        self._closed = False

    # ------------------------------------------------------------------ public

    def record(self, agent: Any, observation: Observation, action: Any) -> None:
        """Record the step ``agent`` just took: ``observation`` it saw, ``action`` it chose.

        Parameters
        ----------
        agent : ZondaAgent
            Anything with ``state()`` (an [`AgentState`][zonda.agent.AgentState]) and,
            for the MPPI rollouts, ``navigator``.
        observation : Observation
            The frame given to ``agent.step``.
        action : DiscreteAction or VelocityCommand
            What ``agent.step`` returned.

        Raises
        ------
        InvalidInputError
            A wrong argument type, a closed recorder, or a step before the last one recorded
            (``agent.reset`` started a new episode: use one recorder per episode).
        """
        if self._closed:
            raise InvalidInputError(f"the recorder of {str(self.path)!r} is closed")
        if not callable(getattr(agent, "state", None)):
            raise InvalidInputError(f"agent must have a state() method, got {describe(agent)}")
        if not isinstance(observation, Observation):
            raise InvalidInputError(
                f"observation must be an Observation, got {describe(observation)}"
            )
        if not isinstance(action, DiscreteAction | VelocityCommand):
            raise InvalidInputError(
                f"action must be a DiscreteAction or a VelocityCommand, got {describe(action)}"
            )
        state = agent.state()
        if state.step < self._last_step:
            raise InvalidInputError(
                f"the agent's step went back from {self._last_step} to {state.step} (a new "
                "episode): record each episode with its own Recorder"
            )
        navigator = getattr(agent, "navigator", None)
        if navigator is not None and hasattr(navigator, "keep_rollouts"):
            navigator.keep_rollouts = self.max_rollouts > 0
        self._last_step = state.step
        rec = self._rec
        self._out.set_time(int(state.step), float(observation.timestamp_s))
        self._log_status(state)
        self._log_events(state)
        if self.camera_every and state.step % self.camera_every == 0:
            fresh = observation.intrinsics != self._intrinsics
            self._intrinsics = observation.intrinsics
            log_camera(rec, self._rr, "camera", observation, depth_mm=True, pinhole=fresh)
        fmap, floor = state.floor_map, state.floor_id
        if fmap is not None and floor is not None:
            if floor not in self._floors_logged:
                self._floors_logged.add(floor)
                self._send_blueprint()
            if self._floor is not None and self._floor != floor:
                for name in _WHILE_THERE:  # the robot left that floor
                    self._out.clear(f"floor/{self._floor}/{name}")
            self._floor = floor
            base = f"floor/{floor}"
            full = state.step % self.map_every == 0 or floor not in self._windows
            if full:
                self._log_maps(base, floor, fmap, state)
            self._log_plan(base, fmap.grid, state)
            self._log_robot(base, floor, fmap.grid, observation.base2world, trail=full)
            self._log_mppi(base, fmap.grid, state)
            self._log_people(base, fmap.grid, state)
            self._log_objects(base, fmap, state)
            self._log_stairs(base, floor, fmap.grid, state)
        self._log_graph(state)
        self._log_verification(state)
        self.steps += 1
        if self.steps % FLUSH_STEPS == 0:
            self._out.flush()

    def close(self) -> None:
        """Write out what is buffered and close the file (later `record` calls raise)."""
        if self._closed:
            return
        self._closed = True
        self._out.flush()
        self._rec.flush()
        self._rec.disconnect()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Recorder({str(self.path)!r}, steps={self.steps})"

    # ------------------------------------------------------------------ per step

    def _log_status(self, state: Any) -> None:
        floor = "-" if state.floor_id is None else str(state.floor_id)
        lines = [
            f"**{state.mode.value}**",
            f"target {state.target!r} (room prior {state.room}), floor {floor}",
            f"candidate {state.candidate_id}, candidates {list(state.candidates)}",
        ]
        if state.stop_reason is not None:
            lines.append(f"stopped: {state.stop_reason}")
        text = "\n\n".join(lines)
        if text != self._status:
            self._status = text
            self._rec.log("agent/status", self._rr.TextDocument(text, media_type="text/markdown"))

    def _log_events(self, state: Any) -> None:
        rr = self._rr
        events = state.events
        for event in events[self._events_seen :]:
            level = _LEVELS.get(str(event.kind), "INFO")
            self._rec.log("events", rr.TextLog(f"[{event.kind}] {event.message}", level=level))
        self._events_seen = len(events)

    def _log_maps(self, base: str, floor: int, fmap: Any, state: Any) -> None:
        rr, rec = self._rr, self._rec
        grid = fmap.grid
        trav = fmap.traversable
        seen = trav.observed | fmap.semantic.observed
        window = MapWindow.covering(seen, previous=self._windows.get(floor))
        if window != self._windows.get(floor):
            u0, v0 = window.translation(grid.shape[0])
            rec.log(f"{base}/maps", rr.Transform3D(translation=[u0, v0, 0.0]))
            self._windows[floor] = window
            if floor not in self._class_names:
                rec.log(
                    f"{base}/maps/traversable",
                    rr.AnnotationContext(
                        [
                            rr.AnnotationInfo(id=i, label=n, color=c)
                            for i, (n, c) in enumerate(
                                zip(TRAVERSABLE_CLASSES, _TRAV_COLOURS, strict=True)
                            )
                        ]
                    ),
                    static=True,
                )
                rec.log(
                    f"{base}/maps/dynamic",
                    rr.AnnotationContext(
                        [
                            rr.AnnotationInfo(id=0, label="clear", color=(0, 0, 0, 0)),
                            rr.AnnotationInfo(id=1, label="people", color=(220, 40, 200, 255)),
                        ]
                    ),
                    static=True,
                )
        crop = window.crop  # crop first: every conversion below runs on the window only
        self._out.image(
            f"{base}/maps/traversable",
            traversable_classes(crop(trav.traversable), crop(trav.obstacle)),
            rr.SegmentationImage,
            draw_order=0.0,
        )
        observed = crop(fmap.semantic.observed)
        self._out.image(
            f"{base}/maps/semantic",
            heat_rgba(normalized(crop(fmap.semantic.score), observed), observed),
            rr.Image,
            draw_order=1.0,
        )
        objects = fmap.objects
        names = list(objects.class_names)
        if self._class_names.get(floor) != len(names):
            self._class_names[floor] = len(names)
            rec.log(
                f"{base}/maps/objects",
                rr.AnnotationContext(
                    [rr.AnnotationInfo(id=0, label="none", color=(0, 0, 0, 0))]
                    + [
                        rr.AnnotationInfo(id=i + 1, label=n, color=tuple(_colours(i)))
                        for i, n in enumerate(names)
                    ]
                ),
                static=True,
            )
        dtype = np.uint8 if len(names) < 255 else np.uint16
        self._out.image(
            f"{base}/maps/objects",
            (crop(objects.bev_labels()) + 1).astype(dtype),
            rr.SegmentationImage,
            draw_order=2.0,
            opacity=0.8,
        )
        conf = np.rint(np.clip(crop(objects.bev_confidence()), 0.0, 1.0) * 255.0)
        self._out.image(f"{base}/maps/confidence", conf.astype(np.uint8), rr.Image, draw_order=1.5)
        if state.dynamic is not None and state.dynamic.shape == grid.shape:
            self._out.image(
                f"{base}/maps/dynamic",
                crop(state.dynamic).astype(np.uint8),
                rr.SegmentationImage,
                draw_order=3.0,
                opacity=0.6,
            )
        else:
            self._out.clear(f"{base}/maps/dynamic")

    def _log_plan(self, base: str, grid: GridSpec, state: Any) -> None:
        rr = self._rr
        plan = state.exploration
        if plan is None or len(plan.frontiers) == 0:
            self._out.clear(f"{base}/frontiers")
            self._out.clear(f"{base}/blocks")
        elif self._out.fresh(f"{base}/frontiers", plan):
            self._log_frontiers(base, grid, plan)
        if state.goal_rc is not None:
            if self._out.fresh(f"{base}/goal", tuple(state.goal_rc)):
                self._out.log(
                    f"{base}/goal",
                    rr.Points2D(
                        cells_to_pixels(grid, [state.goal_rc]),
                        colors=[(255, 30, 30)],
                        radii=3.0,
                        labels=["goal"],
                        draw_order=20.0,
                    ),
                )
        else:
            self._out.clear(f"{base}/goal")
        if state.path_rc is not None and len(state.path_rc) > 1:
            if self._out.fresh(f"{base}/path", state.path_rc):
                self._out.log(
                    f"{base}/path",
                    rr.LineStrips2D(
                        [cells_to_pixels(grid, state.path_rc)],
                        colors=[(255, 60, 60)],
                        radii=0.6,
                        draw_order=19.0,
                    ),
                )
        else:
            self._out.clear(f"{base}/path")

    def _log_frontiers(self, base: str, grid: GridSpec, plan: Any) -> None:
        rr = self._rr
        fr = plan.frontiers
        block_of_cell = plan.block_labels[fr.labels]
        self._out.log(
            f"{base}/frontiers",
            rr.Points2D(
                cells_to_pixels(grid, fr.cells),
                colors=_colours(block_of_cell),
                radii=0.5,
                class_ids=block_of_cell,
                draw_order=10.0,
            ),
        )
        self._out.log(
            f"{base}/frontiers/goals",
            rr.Points2D(
                cells_to_pixels(grid, fr.representatives),
                colors=_colours(plan.block_labels),
                radii=1.0,
                labels=[f"{v:.2f}" for v in plan.frontier_values.tolist()],
                draw_order=11.0,
            ),
        )
        scores = plan.block_scores
        if len(scores) > 0:
            reps = fr.representatives[scores.medoids]
            self._out.log(
                f"{base}/blocks",
                rr.Points2D(
                    cells_to_pixels(grid, reps),
                    colors=_colours(np.arange(len(scores))),
                    radii=2.5,
                    labels=[
                        f"block {b}: V {v:.2f} (s {s:.2f}, d {d:.1f} m, r {r:.2f})"
                        for b, (v, s, d, r) in enumerate(
                            zip(
                                scores.scores.tolist(),
                                scores.s_max.tolist(),
                                scores.d_center_m.tolist(),
                                scores.r_sem.tolist(),
                                strict=True,
                            )
                        )
                    ],
                    draw_order=12.0,
                ),
            )
        else:
            self._out.clear(f"{base}/blocks")

    def _log_robot(
        self, base: str, floor: int, grid: GridSpec, pose: FloatArray, *, trail: bool
    ) -> None:
        rr = self._rr
        here = world_to_pixels(grid, pose[None, :2, 3])[0]
        yaw = yaw_of(pose)
        length = 0.5 / grid.resolution_m
        self._out.style(
            f"{base}/robot",
            "Arrows2D",
            colors=[(0, 90, 255)],
            radii=1.0,
            labels=["robot"],
            draw_order=30.0,
        )
        self._out.buffer(
            f"{base}/robot",
            "Arrows2D",
            origins=here[None],
            vectors=np.array([[length * np.cos(yaw), -length * np.sin(yaw)]]),
        )
        points = self._trails.setdefault(floor, [])
        points.append(here)
        if trail and len(points) > 1:
            self._out.log(
                f"{base}/trail",
                rr.LineStrips2D(
                    [np.asarray(points)], colors=[(0, 90, 255)], radii=0.4, draw_order=18.0
                ),
            )

    def _log_mppi(self, base: str, grid: GridSpec, state: Any) -> None:
        result = state.mppi
        if result is None:
            self._out.clear(f"{base}/mppi")
            return
        self._out.style(
            f"{base}/mppi/chosen", "LineStrips2D", colors=[(0, 200, 90)], radii=0.6, draw_order=22.0
        )
        self._out.buffer(
            f"{base}/mppi/chosen",
            "LineStrips2D",
            strips=[world_to_pixels(grid, result.trajectory[:, :2])],
        )
        rollouts, costs = result.rollouts, result.rollout_costs
        if rollouts is None or costs is None or self.max_rollouts == 0:
            self._out.clear(f"{base}/mppi/rollouts")
            return
        order = np.argsort(costs, kind="stable")
        pick = order[np.linspace(0, len(order) - 1, min(self.max_rollouts, len(order))).astype(int)]
        k, t = len(pick), rollouts.shape[1]
        px = world_to_pixels(grid, rollouts[pick, :, :2].reshape(-1, 2)).reshape(k, t, 2)
        finite = np.isfinite(costs[pick])
        rank = np.linspace(0.0, 1.0, k) if k > 1 else np.zeros(k)
        colours = np.stack(
            [255 * rank, 200 * (1.0 - rank), 60 + 0 * rank, np.where(finite, 110, 40)], axis=1
        ).astype(np.uint8)
        self._out.style(f"{base}/mppi/rollouts", "LineStrips2D", radii=0.2, draw_order=21.0)
        self._out.buffer(f"{base}/mppi/rollouts", "LineStrips2D", strips=list(px), colors=colours)

    def _log_people(self, base: str, grid: GridSpec, state: Any) -> None:
        tracks = state.tracks
        if not tracks:
            self._out.clear(f"{base}/people")
            return
        positions = np.array([np.asarray(t.position) for t in tracks])
        confirmed = np.array([t.confirmed for t in tracks])
        self._out.style(f"{base}/people/tracks", "Points2D", radii=2.0, draw_order=25.0)
        self._out.buffer(
            f"{base}/people/tracks",
            "Points2D",
            positions=world_to_pixels(grid, positions),
            colors=np.where(confirmed[:, None], [[220, 40, 200]], [[150, 150, 150]]).astype(
                np.uint8
            ),
            labels=[f"#{t.track_id}{'' if t.confirmed else ' (tentative)'}" for t in tracks],
        )
        pred = state.predictions
        if pred is not None and len(pred) > 0:
            n, p = pred.shape[:2]
            px = world_to_pixels(grid, pred.reshape(-1, 2)).reshape(n, p, 2)
            self._out.style(
                f"{base}/people/predictions",
                "LineStrips2D",
                colors=[(220, 40, 200)],
                radii=0.5,
                draw_order=24.0,
            )
            self._out.buffer(f"{base}/people/predictions", "LineStrips2D", strips=list(px))
        else:
            self._out.clear(f"{base}/people/predictions")

    def _log_objects(self, base: str, fmap: Any, state: Any) -> None:
        rr = self._rr
        grid = fmap.grid
        instances = fmap.objects.last_instances()
        key = tuple((i.id, i.label, round(i.confidence, 2), len(i.cells)) for i in instances)
        if instances and self._out.fresh(f"{base}/objects", key):
            self._out.log(
                f"{base}/objects",
                rr.Points2D(
                    world_to_pixels(grid, np.array([i.centroid_world for i in instances])),
                    radii=1.0,
                    colors=[(250, 250, 250)],
                    labels=[f"{i.label} #{i.id} ({i.confidence:.2f})" for i in instances],
                    draw_order=15.0,
                ),
            )
        elif not instances:
            self._out.clear(f"{base}/objects")
        by_id = {i.id: i for i in instances}
        cands = [by_id[c] for c in state.candidates if c in by_id]
        shown = (state.candidate_id, *((c.id, round(c.confidence, 2)) for c in cands))
        if cands and self._out.fresh(f"{base}/candidates", shown):
            self._out.log(
                f"{base}/candidates",
                rr.Points2D(
                    world_to_pixels(grid, np.array([c.centroid_world for c in cands])),
                    radii=3.5,
                    colors=[
                        (255, 200, 0) if c.id == state.candidate_id else (255, 240, 150)
                        for c in cands
                    ],
                    labels=[
                        f"{'current ' if c.id == state.candidate_id else ''}candidate "
                        f"#{c.id} ({c.confidence:.2f})"
                        for c in cands
                    ],
                    draw_order=16.0,
                ),
            )
        elif not cands:
            self._out.clear(f"{base}/candidates")

    def _log_stairs(self, base: str, floor: int, grid: GridSpec, state: Any) -> None:
        edges = [e for e in state.floor_graph.edges if floor in (e.from_floor, e.to_floor)]
        if not edges or not self._out.fresh(f"{base}/stairs", (len(edges),)):
            return
        self._out.log(
            f"{base}/stairs",
            self._rr.LineStrips2D(
                [world_to_pixels(grid, e.path[:, :2]) for e in edges],
                colors=[(255, 150, 0)],
                radii=1.0,
                labels=[f"stairs {e.from_floor} -> {e.to_floor}" for e in edges],
                draw_order=17.0,
            ),
        )

    def _log_graph(self, state: Any) -> None:
        graph = state.floor_graph
        ids = list(graph.floor_ids)
        edges = graph.edges
        key = (len(ids), len(edges))
        if key == self._graph_key or not ids:
            return
        self._graph_key = key
        rr = self._rr
        self._rec.log(
            "floors",
            rr.GraphNodes(
                node_ids=[str(f) for f in ids],
                labels=[f"floor {f} (z {graph.base_height(f):.2f} m)" for f in ids],
                positions=[[0.0, -100.0 * graph.base_height(f)] for f in ids],
            ),
            rr.GraphEdges(
                edges=[(str(e.from_floor), str(e.to_floor)) for e in edges],
                graph_type="directed",
            ),
        )

    def _log_verification(self, state: Any) -> None:
        v = state.verification
        if v is None or v is self._verification:
            return
        self._verification = v
        rr, rec = self._rr, self._rec
        verdict = v.verdict
        word = "accepted" if verdict.accepted else "rejected"
        rec.log(
            "verification/verdict",
            rr.TextLog(
                f"instance #{v.instance_id} {word} ({verdict.confidence:.2f}) with "
                f"{len(v.views)} view(s): {verdict.reason}",
                level="INFO" if verdict.accepted else "WARN",
            ),
        )
        self._out.clear("verification/views")
        for i, view in enumerate(v.views):
            entity = f"verification/views/{i}"
            if view.image is not None:
                self._out.log(entity, rr.Image(view.image))
            x0, y0, x1, y1 = np.asarray(view.box_xyxy, dtype=np.float64).tolist()
            self._out.log(
                f"{entity}/box",
                rr.Boxes2D(
                    array=[[x0, y0, x1, y1]],
                    array_format=rr.Box2DFormat.XYXY,
                    labels=[
                        f"{view.label} {view.score:.2f}, {view.distance_m:.1f} m, "
                        f"quality {view.quality:.2f}"
                    ],
                ),
            )

    def _send_blueprint(self) -> None:
        """A layout with a tab per floor seen so far, the camera, verification and events."""
        rrb = self._rr.blueprint
        floors = sorted(self._floors_logged)
        tabs = []
        for f in floors:
            base = f"floor/{f}"
            tabs.append(
                rrb.Horizontal(
                    rrb.Spatial2DView(
                        name=f"floor {f}: plan",
                        origin=base,
                        contents=[
                            f"+ {base}/**",
                            f"- {base}/maps/semantic",
                            f"- {base}/maps/confidence",
                        ],
                    ),
                    rrb.Spatial2DView(
                        name=f"floor {f}: semantic",
                        origin=base,
                        contents=[
                            f"+ {base}/**",
                            f"- {base}/maps/objects",
                            f"- {base}/maps/confidence",
                            f"- {base}/mppi/**",
                        ],
                    ),
                    name=f"floor {f}",
                )
            )
        side = rrb.Vertical(
            rrb.Spatial2DView(name="camera", origin="camera"),
            rrb.Spatial2DView(name="verification", origin="verification/views"),
            rrb.TextDocumentView(name="status", origin="agent/status"),
            rrb.TextLogView(name="events", origin="events"),
        )
        extra = [rrb.GraphView(name="floors", origin="floors")]
        blueprint = rrb.Blueprint(
            rrb.Horizontal(rrb.Tabs(*tabs, *extra), side, column_shares=[3, 1]),
            collapse_panels=False,
        )
        self._rec.send_blueprint(blueprint, make_active=True)
