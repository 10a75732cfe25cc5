"""Rebuild the ``caspr_*`` models of the zoo (src/cdpr/models/) from CASPR's model files.

Usage: ``.venv/bin/python tools/caspr_zoo.py [CASPR_MODELS_DIR]`` (default:
``tests/data/caspr-models/models``).  Each model is imported with :func:`cdpr.load_caspr` as
``cdpr import-caspr`` would (the default stiffness of ideal cables, with its reason in the
notes), then given a description, its source and the robot's own publication, and written
with lists of numbers on one line.  ``tests/test_caspr.py`` checks the shipped files against
a fresh import of the same XML.
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

import cdpr
from cdpr._files import atomic_write_text, load_yaml_text
from cdpr.robot_file import robot_from_dict, robot_to_dict

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "src" / "cdpr" / "models"

CASPR_PAPER = "the CASPR paper (D. Lau et al., IROS 2016), whose example model this is"

#: zoo name -> (folder under CASPR's models/, file stem, cable set, description, the robot's publication)
ZOO: dict[str, tuple[str, str, str, str, str]] = {
    "caspr_ipanema2": (
        "SCDM/spatial_manipulators/IPAnema_2", "IPAnema_2", "original",
        "IPAnema 2 (Fraunhofer IPA) as CASPR describes it. A fully constrained spatial robot with 8 cables "
        "(3R3T), from CASPR's IPAnema_2 model (cable set 'original'). The hand-written model 'ipanema2' has the same "
        "geometry with a stiffness chosen for a Dyneema cable.",
        "A. Pott, H. Mütherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl: IPAnema: a family of cable-driven "
        "parallel robots for industrial applications. Cable-Driven Parallel Robots, Mechanisms and Machine "
        "Science 12, Springer 2013, pp. 119-134.",
    ),
    "caspr_cogiro": (
        "SCDM/spatial_manipulators/CoGiRo", "CoGiRo", "original",
        "CoGiRo (LIRMM / Tecnalia) as CASPR describes it. A large suspended spatial robot with 8 cables (3R3T), "
        "from CASPR's CoGiRo model (cable set 'original'). Suspended: gravity keeps the cables taut, it is not "
        "wrench-closure.",
        "M. Gouttefarde, J.-F. Collard, N. Riehl, C. Baradat: Geometry selection of a redundantly actuated "
        "cable-suspended parallel robot. IEEE Transactions on Robotics 31(2), 2015, pp. 501-510.",
    ),
    "caspr_kntu_planar": (
        "SCDM/planar_manipulators/KNTU_planar", "KNTU_planar", "original",
        "The KNTU planar robot as CASPR describes it. A planar rigid body with 4 cables (1R2T) in a horizontal "
        "plane (Khaje Nasir Toosi University of Technology), from CASPR's KNTU_planar model (cable set "
        "'original').",
        "R. Babaghasabha, M. A. Khosravi, H. D. Taghirad: Adaptive control of KNTU planar cable-driven parallel "
        "robot with uncertainties in dynamic and kinematic parameters. Cable-Driven Parallel Robots, Mechanisms "
        "and Machine Science 32, Springer 2015, pp. 145-159.",
    ),
    "caspr_example_spatial": (
        "examples/Example_spatial", "Example_spatial", "basic_8_cables",
        "CASPR's spatial example, 8 cables. A 3R3T platform in a 1 m cube (cable set 'basic_8_cables'; "
        "the file also has 'basic_7_cables', 'alternative_7_cables' and 'cross_8_cables').",
        CASPR_PAPER,
    ),
    "caspr_example_planar_xy": (
        "examples/Example_planar_XY", "Example_planar_XY", "basic",
        "CASPR's planar example. A 1R2T platform in a 1 m square with 4 cables, in a horizontal plane "
        "(cable set 'basic').",
        CASPR_PAPER,
    ),
    "caspr_example_point_xz": (
        "examples/Example_point_XZ", "Example_point_XZ", "3_cables",
        "CASPR's point-mass example in a vertical plane. A 2T point with 3 cables in CASPR's x-z plane "
        "(cable set '3_cables'; the file also has '4_cables', around another origin).",
        CASPR_PAPER,
    ),
}


class _Dumper(yaml.SafeDumper):
    """Lists of numbers (and lists of such lists) on one line, everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flat = all(isinstance(v, (int, float)) for v in data) or all(
        isinstance(v, list) and all(isinstance(x, (int, float)) for x in v) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=bool(data) and flat)


_Dumper.add_representer(list, _represent_list)


def build(models_dir: Path) -> list[Path]:
    """Write every zoo model; returns the paths written."""
    written = []
    for zoo_name, (folder, stem, cable_set, description, paper) in ZOO.items():
        d = models_dir / folder
        robot = cdpr.load_caspr(d / f"{stem}_bodies.xml", d / f"{stem}_cables.xml", cable_set,
                                name=zoo_name.replace("_", "-"))
        robot.description = description
        robot.notes = {**robot.notes, "licence": "CASPR's model files are BSD-3: see CASPR_LICENSE beside this file."}
        refs = [r for r in robot.references if not r.startswith("CASPR model files:")]
        refs.append(f"CASPR model files: data/model_config/models/{folder}/{stem}_bodies.xml and "
                    f"{stem}_cables.xml (cable set '{cable_set}')")
        if paper != CASPR_PAPER:
            refs.insert(0, paper)
        robot.references = refs
        text = (f"# Converted from CASPR's {stem} model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.\n"
                + yaml.dump(robot_to_dict(robot), Dumper=_Dumper, sort_keys=False, width=110, allow_unicode=True))
        path = OUT / f"{zoo_name}.yaml"
        robot_from_dict(load_yaml_text(text, str(path)), str(path))  # refuse to write what would not load
        atomic_write_text(path, text)
        written.append(path)
    return written


if __name__ == "__main__":
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "tests" / "data" / "caspr-models" / "models"
    for p in build(src):
        print(f"wrote {p.relative_to(ROOT)}")
