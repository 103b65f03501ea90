#!/usr/bin/env python3
"""Replays zerobot's recorded scripted push in MuJoCo and compares the two engines.

    python3 scripts/mujoco_side_by_side.py DIR [--threads N] [--repeats R]

DIR is what `zerobot bench mujoco TASK -o DIR` wrote: `scene.xml` (the scene as MJCF,
runtime/src/mjcf.rs) and `motion.json` (env 0's start, the palm's pose and the finger motors'
target at every physics step, zerobot's own rate and where its object ended). MuJoCo steps the
same motion in as many envs as zerobot did, with `mujoco.rollout` on the same number of threads;
the script prints both rates and their ratio, and how far apart the two engines leave the object
(the physical agreement the comparison rests on). Every env starts alike, as in zerobot's run.
`scripts/mujoco_bench.sh` runs both sides.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=3, help="timed rollouts; the best counts")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of text")
    args = parser.parse_args()
    try:
        record = json.loads((args.dir / "motion.json").read_text())
        model = mujoco.MjModel.from_xml_path(str(args.dir / "scene.xml"))
    except (OSError, ValueError) as error:
        print(f"error: {args.dir}: {error}", file=sys.stderr)
        return 1
    threads = args.threads or record["threads"]
    envs = record["envs"]
    motion = record["motion"]

    data = mujoco.MjData(model)
    object_qpos = model.jnt_qposadr[model.joint("object").id]
    start = record["object_start"]
    data.qpos[object_qpos : object_qpos + 3] = start["position"]
    data.qpos[object_qpos + 3 : object_qpos + 7] = start["quat_wxyz"]
    for side, q in zip(("left", "right"), record["fingers_start"]):
        data.qpos[model.jnt_qposadr[model.joint(f"{side}_finger").id]] = q
    mocap = model.body("palm").mocapid[0]
    data.mocap_pos[mocap] = record["palm_start"]["position"]
    data.mocap_quat[mocap] = record["palm_start"]["quat_wxyz"]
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
    control = np.array(
        [
            [step["finger_target"]] * model.nu + step["palm_position"] + step["palm_quat_wxyz"]
            for step in motion
        ]
    )
    nstep = len(motion)
    initial_states = np.tile(initial, (envs, 1))
    controls = np.tile(control[None], (envs, 1, 1))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    best = float("inf")
    with rollout.Rollout(nthread=threads) as runner:
        for _ in range(max(1, args.repeats)):
            started = time.perf_counter()
            states, _ = runner.rollout(
                model, datas, initial_states, controls, control_spec=control_spec
            )
            best = min(best, time.perf_counter() - started)
    mujoco_rate = envs * nstep / best
    # FULLPHYSICS starts with the time, then qpos.
    end = states[0, -1, 1 + object_qpos : 1 + object_qpos + 3]
    spread = float(np.max(np.linalg.norm(states[:, -1, 1 + object_qpos : 1 + object_qpos + 3] - end, axis=1)))
    zerobot_end = np.array(record["object_end"]["position"])
    begin = np.array(start["position"])
    result = {
        "envs": envs,
        "threads": threads,
        "physics_steps": nstep,
        "zerobot_physics_steps_per_s": record["physics_steps_per_s"],
        "mujoco_physics_steps_per_s": mujoco_rate,
        "ratio_zerobot_to_mujoco": record["physics_steps_per_s"] / mujoco_rate,
        "zerobot_pushed_mm": float(np.linalg.norm(zerobot_end - begin) * 1e3),
        "mujoco_pushed_mm": float(np.linalg.norm(end - begin) * 1e3),
        "end_apart_mm": float(np.linalg.norm(end - zerobot_end) * 1e3),
        "mujoco_envs_spread_mm": spread * 1e3,
        "mujoco_version": mujoco.__version__,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"mujoco   {envs} envs × {nstep} physics steps, {threads} threads: "
        f"{mujoco_rate:.0f} physics steps/s (MuJoCo {mujoco.__version__}, best of {args.repeats})"
    )
    print(
        f"zerobot  {record['physics_steps_per_s']:.0f} physics steps/s: "
        f"{result['ratio_zerobot_to_mujoco']:.2f}× MuJoCo's"
    )
    print(
        f"agreement: the object moved {result['zerobot_pushed_mm']:.1f} mm in zerobot, "
        f"{result['mujoco_pushed_mm']:.1f} mm in MuJoCo; the ends are "
        f"{result['end_apart_mm']:.1f} mm apart"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
