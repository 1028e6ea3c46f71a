"""Evaluate ZondaAgent on a habitat-lab ObjectNav split (HM3D by default).

Not run in CI: it needs habitat-lab and habitat-sim, the HM3D scenes and ObjectNav episodes,
torch + transformers for the detector and embedder, and a VLM server. Everything zonda-specific
is in ``zonda.adapters``; the loop below is all the glue there is.

Setup (see habitat-lab's README for the datasets)::

    conda install habitat-sim -c conda-forge -c aihabitat     # or a pip wheel
    pip install habitat-lab "zonda[hf,vlm]" torch
    # a VLM served with an OpenAI-compatible API, e.g.
    vllm serve Qwen/Qwen2.5-VL-7B-Instruct --port 8000

Run::

    python examples/habitat_objectnav.py \\
        --habitat-config benchmark/nav/objectnav/objectnav_hm3d.yaml \\
        --vlm-url http://localhost:8000/v1 --vlm-model Qwen/Qwen2.5-VL-7B-Instruct \\
        --episodes 50 --device cuda

With DashScope (the paper's Qwen3-VL-Flash) use
``--vlm-url https://dashscope-intl.aliyuncs.com/compatible-mode/v1 --vlm-model qwen3-vl-flash``
and put the key in ``DASHSCOPE_API_KEY``.

Poses: ``--pose agent_state`` (default) reads the simulator's agent state, which carries the
height zonda needs to tell floors apart; ``--pose gps`` uses only the ObjectNav GPS+compass
sensors (the challenge's inputs; 2-D GPS has no height, so enable 3-D GPS in the task config
for multi-floor scenes).

It prints one line per episode and the mean success and SPL at the end (habitat-lab's own
``success`` and ``spl`` measures).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from zonda import ZondaAgent, ZondaConfig
from zonda.adapters.habitat import (
    HM3D_OBJECTNAV_CATEGORIES,
    HabitatSensorSpec,
    action_to_habitat,
    agent_state_to_poses,
    objectgoal_label,
    observation_from_habitat,
)
from zonda.adapters.hf import GroundingDinoDetector, HFImageTextEmbedder, OwlV2Detector
from zonda.adapters.openai_compat import OpenAICompatibleVLM

STEP_S = 0.1
"""Nominal seconds per Habitat step (Habitat has no clock; the tracker needs time stamps)."""


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--habitat-config", default="benchmark/nav/objectnav/objectnav_hm3d.yaml")
    parser.add_argument("--split", default="val")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--detector", choices=("owlv2", "grounding-dino"), default="owlv2")
    parser.add_argument("--embedder", default="openai/clip-vit-base-patch32")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--vlm-url", default="http://localhost:8000/v1")
    parser.add_argument("--vlm-model", default="Qwen/Qwen2.5-VL-7B-Instruct")
    parser.add_argument("--api-key-env", default="DASHSCOPE_API_KEY")
    parser.add_argument("--pose", choices=("agent_state", "gps"), default="agent_state")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


def build_env(config_path: str, split: str):
    import habitat  # habitat-lab; imported here so that --help works without it
    from habitat.config import read_write

    config = habitat.get_config(config_path)
    with read_write(config):
        config.habitat.dataset.split = split
    return habitat.Env(config=config), config


def categories_of(env) -> tuple[str, ...]:
    """Goal category names by ``objectgoal`` id, from the dataset when it says."""
    mapping = getattr(env._dataset, "category_to_task_category_id", None)
    if not mapping:
        return HM3D_OBJECTNAV_CATEGORIES
    return tuple(name for name, _ in sorted(mapping.items(), key=lambda kv: kv[1]))


def main() -> None:
    args = parse_args()
    env, habitat_config = build_env(args.habitat_config, args.split)
    spec = HabitatSensorSpec.from_habitat_config(habitat_config)
    categories = categories_of(env)

    # zonda's maps must use the sensor's depth range and camera height.
    config = ZondaConfig().with_updates(
        {
            "robot": {"camera_height_m": spec.position_m[1]},
            "maps": {"min_depth_m": spec.min_depth_m, "max_depth_m": spec.max_depth_m},
            "control": {"action_space": "discrete"},
            "agent": {"max_steps": 500},
        }
    )
    if args.detector == "owlv2":
        detector = OwlV2Detector(device=args.device)
    else:
        detector = GroundingDinoDetector(device=args.device)
    embedder = HFImageTextEmbedder(args.embedder, device=args.device)
    vlm = OpenAICompatibleVLM(
        args.vlm_url,
        args.vlm_model,
        api_key=os.environ.get(args.api_key_env),
        timeout_s=10.0,
        total_timeout_s=config.verify.time_budget_s,  # a late answer counts as a failure
    )
    agent = ZondaAgent(
        config,
        detector=detector,
        embedder=embedder,
        room_prior=vlm,
        verifier=vlm,
        floor_reasoner=vlm,
        rng=args.seed,
    )

    results = []
    for episode in range(args.episodes):
        observations = env.reset()
        target = objectgoal_label(observations["objectgoal"], categories)
        agent.reset(target)
        steps, started = 0, time.perf_counter()
        while not env.episode_over:
            if args.pose == "agent_state":
                state = env.sim.get_agent_state()
                base2world, _ = agent_state_to_poses(state.position, state.rotation, spec=spec)
            else:
                base2world = None  # from the gps and compass observations
            frame = observation_from_habitat(
                observations, spec, timestamp_s=steps * STEP_S, base2world=base2world
            )
            action = agent.step(frame)
            observations = env.step(action_to_habitat(action))
            steps += 1
        metrics = env.get_metrics()
        results.append((metrics["success"], metrics["spl"]))
        print(
            f"episode {episode:4d} {env.current_episode.episode_id:>8} {target:<12} "
            f"success {metrics['success']:.0f}  spl {metrics['spl']:.3f}  steps {steps:3d}  "
            f"mode {agent.state().mode.value:<12} {time.perf_counter() - started:6.1f} s"
        )
    success, spl = np.mean(results, axis=0) if results else (float("nan"), float("nan"))
    print(f"{len(results)} episodes: success {success:.3f}  SPL {spl:.3f}")
    vlm.close()
    env.close()


if __name__ == "__main__":
    main()
