#!/usr/bin/env python3
"""Builds the ACDC-NN retrieval library (tasks/assets/library/) from third-party object sets
that ship in Python packages: robosuite 1.5.2 (MIT) and pybullet 3.2.7's pybullet_data (zlib).

    python3 scripts/library_from_packages.py [--wheels DIR] [OUT]

OUT defaults to tasks/assets/library. Without --wheels the two wheels are fetched with
`pip download --no-deps` (pybullet's for manylinux2014_x86_64 / CPython 3.11: only its data
files are used, so any platform's wheel gives the same meshes). Standard library only.

Every mesh is written in its object frame: the package's scale and visual rotation applied,
then the origin moved to the bounding-box centre; metres. Where the package gives no scale the
entry names the size it is scaled to. The task objects of this repository are procedural
(assetgen) and none of them is in either set; the compiler also refuses to retrieve a library
mesh that is the task's own mesh (compiler/src/real2sim/library.rs).

Deterministic: the same wheels give byte-identical files.
"""

import argparse
import math
import os
import struct
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile

ROBOSUITE = ("robosuite", "1.5.2")
PYBULLET = ("pybullet", "3.2.7")
ROBOSUITE_OBJECTS = "robosuite/models/assets/objects"

# (name, what, package, mesh path in the wheel, how it is scaled and turned)
#   ("xml", PATH)     : scale from the robosuite MJCF <mesh scale>
#   ("urdf", PATH)    : scale and visual rpy from the pybullet URDF
#   ("size", METRES)  : the package gives no scale: largest extent scaled to METRES
ENTRIES = [
    ("rs_bottle", "bottle", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/bottle.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/bottle.xml")),
    ("rs_bread", "loaf of bread", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/bread.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/bread.xml")),
    ("rs_can", "soda can", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/can.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/can.xml")),
    ("rs_cereal", "cereal box", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/cereal.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/cereal.xml")),
    ("rs_lemon", "lemon", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/lemon.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/lemon.xml")),
    ("rs_milk", "milk carton", ROBOSUITE, f"{ROBOSUITE_OBJECTS}/meshes/milk.obj",
     ("xml", f"{ROBOSUITE_OBJECTS}/milk.xml")),
    ("pb_mug", "mug", PYBULLET, "pybullet_data/objects/mug.obj",
     ("urdf", "pybullet_data/objects/mug.urdf")),
    ("pb_lego", "toy brick", PYBULLET, "pybullet_data/lego/lego.obj",
     ("urdf", "pybullet_data/lego/lego.urdf")),
    ("pb_tray", "tray", PYBULLET, "pybullet_data/tray/tray_textured.obj",
     ("urdf", "pybullet_data/tray/traybox.urdf")),
    ("pb_jenga", "wooden block", PYBULLET, "pybullet_data/jenga/jenga.obj",
     ("urdf", "pybullet_data/jenga/jenga.urdf")),
    ("pb_domino", "domino", PYBULLET, "pybullet_data/domino/domino.obj",
     ("urdf", "pybullet_data/domino/domino.urdf")),
    ("pb_concave_box", "open box", PYBULLET, "pybullet_data/toys/concave_box.obj",
     ("size", 0.20)),
    ("pb_torus", "ring", PYBULLET, "pybullet_data/torus/torus_textured.obj", ("size", 0.10)),
    ("pb_bunny", "bunny figure", PYBULLET, "pybullet_data/bunny.obj", ("size", 0.15)),
    ("pb_toy_cylinder", "toy cylinder", PYBULLET, "pybullet_data/toys/cylinder.obj",
     ("size", 0.06)),
    ("pb_toy_prism", "toy prism", PYBULLET, "pybullet_data/toys/prism.obj", ("size", 0.06)),
    ("pb_shape_sorter", "shape sorter", PYBULLET, "pybullet_data/toys/shape_sorter.obj",
     ("size", 0.20)),
] + [
    (f"pb_random_{n:03d}", "random object (procedural, from pybullet_data/random_urdfs)",
     PYBULLET, f"pybullet_data/random_urdfs/{n:03d}/{n:03d}.obj",
     ("urdf", f"pybullet_data/random_urdfs/{n:03d}/{n:03d}.urdf"))
    for n in range(0, 1000, 40)
]

LICENCES = {
    ROBOSUITE: ("MIT", "robosuite-1.5.2.dist-info/licenses/LICENSE"),
    PYBULLET: ("zlib", "pybullet-3.2.7.dist-info/LICENSE.txt"),
}


def fail(message):
    print(f"library_from_packages: {message}", file=sys.stderr)
    sys.exit(1)


def fetch_wheels(folder):
    for name, version, extra in [
        (*ROBOSUITE, []),
        (*PYBULLET, ["--only-binary=:all:", "--platform", "manylinux2014_x86_64",
                     "--python-version", "3.11", "--implementation", "cp"]),
    ]:
        command = [sys.executable, "-m", "pip", "download", "--no-deps", "--quiet",
                   "-d", folder, *extra, f"{name}=={version}"]
        if subprocess.run(command).returncode != 0:
            fail(f"`{' '.join(command)}` failed (is the package index reachable?)")


def find_wheel(folder, package):
    name, version = package
    for file in sorted(os.listdir(folder)):
        if file.startswith(f"{name}-{version}-") and file.endswith(".whl"):
            return os.path.join(folder, file)
    fail(f"no {name}-{version} wheel in {folder}")


def parse_obj(text):
    vertices, triangles = [], []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v" and len(parts) >= 4:
            vertices.append(tuple(float(x) for x in parts[1:4]))
        elif parts[0] == "f" and len(parts) >= 4:
            index = []
            for token in parts[1:]:
                i = int(token.split("/")[0])
                index.append(i - 1 if i > 0 else len(vertices) + i)
            for k in range(1, len(index) - 1):
                triangles.append((index[0], index[k], index[k + 1]))
    return vertices, triangles


def rotation_rpy(roll, pitch, yaw):
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # URDF: R = Rz(yaw) · Ry(pitch) · Rx(roll)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def numbers(text, default):
    return [float(x) for x in text.split()] if text else default


def urdf_transform(xml_text):
    root = ET.fromstring(xml_text)
    visual = root.find(".//visual")
    if visual is None:
        fail("URDF has no <visual>")
    mesh = visual.find("geometry/mesh")
    scale = numbers(mesh.get("scale") if mesh is not None else None, [1.0, 1.0, 1.0])
    origin = visual.find("origin")
    rpy = numbers(origin.get("rpy") if origin is not None else None, [0.0, 0.0, 0.0])
    return scale, rotation_rpy(*rpy)


def mjcf_scale(xml_text):
    root = ET.fromstring(xml_text)
    for mesh in root.iter("mesh"):
        scale = mesh.get("scale")
        return numbers(scale, [1.0, 1.0, 1.0])
    return [1.0, 1.0, 1.0]


def welded(vertices, triangles):
    """Merges vertices at the same position (1e-7 m) and drops degenerate triangles."""
    index_of, out_vertices, remap = {}, [], []
    for v in vertices:
        key = tuple(round(c * 1e7) for c in v)
        if key not in index_of:
            index_of[key] = len(out_vertices)
            out_vertices.append(v)
        remap.append(index_of[key])
    out_triangles = []
    for a, b, c in triangles:
        a, b, c = remap[a], remap[b], remap[c]
        if a != b and b != c and a != c:
            out_triangles.append((a, b, c))
    used = sorted({i for t in out_triangles for i in t})
    compact = {old: new for new, old in enumerate(used)}
    return [out_vertices[i] for i in used], [tuple(compact[i] for i in t) for t in out_triangles]


def convert(wheels, entry):
    name, what, package, path, how = entry
    archive = wheels[package]
    text = archive.read(path).decode("utf-8", errors="replace")
    vertices, triangles = parse_obj(text)
    if not vertices or not triangles:
        fail(f"{path}: no triangles")
    scale, rotation = [1.0, 1.0, 1.0], [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    note = ""
    if how[0] == "urdf":
        scale, rotation = urdf_transform(archive.read(how[1]).decode())
        note = f"scale {' '.join(f'{s:g}' for s in scale)} and visual rotation from `{how[1]}`"
    elif how[0] == "xml":
        scale = mjcf_scale(archive.read(how[1]).decode())
        note = f"scale {' '.join(f'{s:g}' for s in scale)} from `{how[1]}`"
    moved = []
    for v in vertices:
        s = [v[k] * scale[k] for k in range(3)]
        moved.append(tuple(sum(rotation[r][k] * s[k] for k in range(3)) for r in range(3)))
    lo = [min(v[k] for v in moved) for k in range(3)]
    hi = [max(v[k] for v in moved) for k in range(3)]
    if how[0] == "size":
        factor = how[1] / max(hi[k] - lo[k] for k in range(3))
        moved = [tuple(c * factor for c in v) for v in moved]
        lo, hi = [c * factor for c in lo], [c * factor for c in hi]
        note = f"the package gives no scale: largest extent scaled to {how[1] * 100:g} cm"
    centre = [0.5 * (lo[k] + hi[k]) for k in range(3)]
    moved = [tuple(v[k] - centre[k] for k in range(3)) for v in moved]
    moved, triangles = welded(moved, triangles)
    size = [hi[k] - lo[k] for k in range(3)]
    return name, what, package, path, note, moved, triangles, size


def obj_text(name, what, package, path, note, vertices, triangles, size):
    licence = LICENCES[package][0]
    lines = [
        f"# zerobot retrieval-library mesh '{name}': {what}",
        f"# from {package[0]} {package[1]} (licence: {licence}), `{path}`; {note}",
        "# object frame: bounding-box centre at the origin, metres; "
        f"bounding box {size[0]:.4f} x {size[1]:.4f} x {size[2]:.4f} m",
    ]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    return "\n".join(lines) + "\n"


README_HEAD = """# Retrieval library (ACDC-NN baseline)

Built by `python3 scripts/library_from_packages.py` from two third-party object sets that ship
in Python packages (fetched with `pip download --no-deps`); do not edit by hand. None of these
objects is a task object (the task objects are procedural, made by assetgen), and the compiler
refuses to retrieve a library mesh that is the task's own mesh (the same file, or the same
geometry moved or scaled).

- **robosuite 1.5.2** (MIT, `LICENSES/robosuite.txt`): the household objects of
  `robosuite/models/assets/objects/meshes/`, at the scale of their MJCF files.
- **pybullet 3.2.7**, `pybullet_data` (zlib, `LICENSES/pybullet.txt`): the tabletop objects
  and toys with their URDF scale and visual rotation (or a stated size where none is given),
  and every 40th of the 1,000 procedural `random_urdfs` objects.

The ACDC-NN stand-in retrieves by the view's shape (the partial cloud's proportions, a D2 shape
distribution and, weakly, its size; `compiler/src/real2sim/library.rs`), not by the true mesh.
Appearance is not used: half of these meshes have no texture.

| file | what | source | bounding box (m) | triangles |
|---|---|---|---|---|
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", default="tasks/assets/library")
    parser.add_argument("--wheels", help="a folder holding the two wheels (else pip downloads them)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as temporary:
        folder = args.wheels or temporary
        if not args.wheels:
            fetch_wheels(folder)
        wheels = {p: zipfile.ZipFile(find_wheel(folder, p)) for p in (ROBOSUITE, PYBULLET)}
        converted = [convert(wheels, entry) for entry in ENTRIES]
        os.makedirs(os.path.join(args.out, "LICENSES"), exist_ok=True)
        for file in sorted(os.listdir(args.out)):
            if file.endswith(".obj"):
                os.remove(os.path.join(args.out, file))
        readme = README_HEAD
        for name, what, package, path, note, vertices, triangles, size in converted:
            write(os.path.join(args.out, f"{name}.obj"),
                  obj_text(name, what, package, path, note, vertices, triangles, size))
            readme += (f"| `{name}.obj` | {what} | {package[0]} {package[1]}: `{path}` | "
                       f"{size[0]:.3f} × {size[1]:.3f} × {size[2]:.3f} | {len(triangles)} |\n")
        write(os.path.join(args.out, "README.md"), readme)
        for package, (_, member) in LICENCES.items():
            write(os.path.join(args.out, "LICENSES", f"{package[0]}.txt"),
                  wheels[package].read(member).decode())
    print(f"{len(converted)} meshes in {args.out}")


def write(path, text):
    """Atomic: a temporary file in the same folder, then a rename."""
    temporary = path + ".tmp"
    with open(temporary, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    os.replace(temporary, path)


if __name__ == "__main__":
    main()
