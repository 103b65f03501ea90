#!/usr/bin/env python3
"""Replays zerobot's recorded scripted push in MuJoCo and compares the two engines.

    python3 scripts/mujoco_side_by_side.py DIR [--threads N] [--repeats R] [--substeps 1,5] [--json]

DIR is what `zerobot bench mujoco TASK -o DIR` wrote: `scene.xml` (the scene as MJCF,
runtime/src/mjcf.rs: the palm a free body welded to the mocap body `palm_target`) and
`motion.json` (env 0's start, the palm's pose and the finger motors' target at every physics
step, where zerobot's object was after every control step, zerobot's own rate). MuJoCo steps the
same motion in as many envs as zerobot did, with `mujoco.rollout` on the same number of threads,
once per entry of `--substeps`: MuJoCo steps per zerobot physics step (1: the same time step; 5:
a fifth of it, the palm's target interpolated in between). For each it prints MuJoCo's rate in
zerobot physics steps per second (simulated time per wall-clock time, in zerobot's steps),
zerobot's rate and their ratio, and how far apart the two engines leave the object, at the end
and at worst along the way (the physical agreement the comparison rests on). Every env starts
alike, as in zerobot's run. `scripts/mujoco_bench.sh` runs both sides.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout


def run(model_path, record, threads, repeats, substeps):
    model = mujoco.MjModel.from_xml_path(str(model_path))
    model.opt.timestep = record["physics_dt"] / substeps
    envs = record["envs"]
    motion = record["motion"]

    data = mujoco.MjData(model)
    object_qpos = model.jnt_qposadr[model.joint("object").id]
    palm_qpos = model.jnt_qposadr[model.joint("palm").id]
    start = record["object_start"]
    palm = record["palm_start"]
    data.qpos[object_qpos : object_qpos + 3] = start["position"]
    data.qpos[object_qpos + 3 : object_qpos + 7] = start["quat_wxyz"]
    data.qpos[palm_qpos : palm_qpos + 3] = palm["position"]
    data.qpos[palm_qpos + 3 : palm_qpos + 7] = palm["quat_wxyz"]
    for side, q in zip(("left", "right"), record["fingers_start"]):
        data.qpos[model.jnt_qposadr[model.joint(f"{side}_finger").id]] = q
    mocap = model.body("palm_target").mocapid[0]
    data.mocap_pos[mocap] = palm["position"]
    data.mocap_quat[mocap] = palm["quat_wxyz"]
    data.ctrl[:] = record["fingers_start"]
    mujoco.mj_forward(model, data)

    state_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(model, state_spec))
    mujoco.mj_getState(model, data, initial, state_spec)
    control_spec = (
        mujoco.mjtState.mjSTATE_CTRL
        | mujoco.mjtState.mjSTATE_MOCAP_POS
        | mujoco.mjtState.mjSTATE_MOCAP_QUAT
    )
    # Each zerobot physics step becomes `substeps` MuJoCo steps, the target's position
    # interpolated linearly from the previous step's (its rotation held: the pushes turn
    # little within one physics step).
    rows = []
    previous = np.array(palm["position"])
    for step in motion:
        target = np.array(step["palm_position"])
        for k in range(1, substeps + 1):
            position = previous + (target - previous) * k / substeps
            rows.append([step["finger_target"]] * model.nu + list(position) + step["palm_quat_wxyz"])
        previous = target
    control = np.array(rows)
    nstep = len(rows)
    initial_states = np.tile(initial, (envs, 1))
    controls = np.tile(control[None], (envs, 1, 1))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    best = float("inf")
    with rollout.Rollout(nthread=threads) as runner:
        for _ in range(max(1, repeats)):
            started = time.perf_counter()
            states, _ = runner.rollout(
                model, datas, initial_states, controls, control_spec=control_spec
            )
            best = min(best, time.perf_counter() - started)
    # Simulated time per wall-clock second, in zerobot physics steps.
    rate = envs * len(motion) / best
    # FULLPHYSICS starts with the time, then qpos.
    positions = states[:, :, 1 + object_qpos : 1 + object_qpos + 3]
    end = positions[0, -1]
    spread = float(np.max(np.linalg.norm(positions[:, -1] - end, axis=1)))
    per_control = record["substeps"] * substeps
    path = np.array(record.get("object_path", []))
    along = positions[0, per_control - 1 :: per_control][: len(path)]
    worst = float(np.max(np.linalg.norm(along - path[: len(along)], axis=1))) if len(path) else None
    zerobot_end = np.array(record["object_end"]["position"])
    begin = np.array(start["position"])
    return {
        "substeps": substeps,
        "timestep_s": model.opt.timestep,
        "mujoco_physics_steps_per_s": rate,
        "ratio_zerobot_to_mujoco": record["physics_steps_per_s"] / rate,
        "mujoco_pushed_mm": float(np.linalg.norm(end - begin) * 1e3),
        "end_apart_mm": float(np.linalg.norm(end - zerobot_end) * 1e3),
        "worst_apart_mm": None if worst is None else worst * 1e3,
        "mujoco_envs_spread_mm": spread * 1e3,
        "zerobot_pushed_mm": float(np.linalg.norm(zerobot_end - begin) * 1e3),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=3, help="timed rollouts; the best counts")
    parser.add_argument(
        "--substeps", default="1,5", help="MuJoCo steps per zerobot physics step, comma-separated"
    )
    parser.add_argument("--json", action="store_true", help="one JSON object instead of text")
    args = parser.parse_args()
    try:
        record = json.loads((args.dir / "motion.json").read_text())
        substeps = [int(s) for s in args.substeps.split(",")]
        if any(s < 1 for s in substeps):
            raise ValueError("--substeps: each entry must be at least 1")
        threads = args.threads or record["threads"]
        runs = [run(args.dir / "scene.xml", record, threads, args.repeats, s) for s in substeps]
    except (OSError, ValueError, KeyError) as error:
        print(f"error: {args.dir}: {error}", file=sys.stderr)
        return 1
    result = {
        "envs": record["envs"],
        "threads": threads,
        "physics_steps": len(record["motion"]),
        "zerobot_physics_steps_per_s": record["physics_steps_per_s"],
        "mujoco_version": mujoco.__version__,
        "runs": runs,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"zerobot  {record['envs']} envs × {len(record['motion'])} physics steps of "
        f"{record['physics_dt'] * 1e3:g} ms, {threads} threads: "
        f"{record['physics_steps_per_s']:.0f} physics steps/s; object pushed "
        f"{runs[0]['zerobot_pushed_mm']:.1f} mm"
    )
    for r in runs:
        print(
            f"mujoco   {r['timestep_s'] * 1e3:g} ms steps ({r['substeps']} per zerobot step): "
            f"{r['mujoco_physics_steps_per_s']:.0f} zerobot-steps/s (MuJoCo {mujoco.__version__}, "
            f"best of {args.repeats}); zerobot is {r['ratio_zerobot_to_mujoco']:.2f}× its rate; "
            f"object pushed {r['mujoco_pushed_mm']:.1f} mm, ends {r['end_apart_mm']:.1f} mm from "
            f"zerobot's ({r['worst_apart_mm']:.1f} mm at worst along the way)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
