"""Check in physics whether a planned grasp holds: squeeze, then shake in six directions.

  python -m drake_grasp.validate DIR/result.json [--protocol NAME] [--mu MU] [--density RHO]
                                 [--out FILE] [--meshcat] [--json]

The hand is welded at the planned palm pose, the object is a free body (its mesh's mass
properties), the joints are PD-driven from the planned posture to a squeeze target within their
URDF effort limits, and then a force at the object's centre of mass pushes it along each
direction of the protocol. Protocols (every parameter is written into the output; exact
definitions in docs/validate.md):

  dexgraspbench  DexGraspBench main: mass 0.1 kg, μ 0.6, force 10·m along ±x ±y ±z, reset
                 before each, 2 s each; passes if it moves < 5 cm and turns < 15°; an initial
                 penetration > 1 cm fails outright (the default)
  gravity6       DexGraspNet: the object's weight m·9.81 along ±x ±y ±z, reset before each,
                 1 s each, 500 kg/m³; passes if it moves < 2 cm
  push           D(R,O): m·0.5 along +x +y +z −x −y −z in turn without reset, 1 s each;
                 passes while the total displacement stays ≤ 2 cm

--mu overrides the protocol's friction coefficient (gravity6 and push default to the μ the
grasp was planned with); --density [kg/m³] sets the object's density (and replaces
dexgraspbench's fixed 0.1 kg). The terminal shows one row per direction (displacement [mm],
rotation [deg], hand links still touching, pass) and the score k/6; --json prints the
validation JSON on stdout instead. validation.json is written beside result.json (or to
--out FILE), atomically. --meshcat shows the shake live in Meshcat (localhost) and also writes
validation.html beside the JSON: an offline replay (Open Controls → Animations → play).

Exit status: 0 whether or not the grasp holds, 1 a simulation failure, 2 bad input (one line
on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence

from drake_grasp.cli import OneLineParser, finite_float
from drake_grasp.errors import DrakeGraspError, InputError
from drake_grasp.validate.protocols import PROTOCOL_NAMES, get_protocol

VALIDATION_JSON = "validation.json"
VALIDATION_HTML = "validation.html"
DEFAULT_PROTOCOL = "dexgraspbench"


def resolve_protocol(name, *, mu=None, density=None, planned_mu=None):
    """The named protocol with ``--mu``/``--density`` applied and its μ resolved.

    Args:
        name: a protocol name or Protocol.
        mu, density: overrides (None: the protocol's).
        planned_mu: the μ the grasp was planned with, for protocols whose ``mu`` is None.

    Raises:
        InputError: unknown protocol, μ ≤ 0 or density ≤ 0 (one line).
    """
    _check_positive("--mu", mu, "the Coulomb friction coefficient, e.g. 0.5")
    _check_positive("--density", density, "the object's density in kg/m³, e.g. 500")
    protocol = get_protocol(name).with_overrides(mu=mu, density=density)
    if protocol.mu is None:
        protocol = protocol.with_overrides(mu=planned_mu if planned_mu is not None else 1.0)
    return protocol


def _check_positive(flag, value, hint):
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise InputError(f"{flag} must be a finite number > 0, got {value!r} ({hint})")


def validate_result(path, protocol=DEFAULT_PROTOCOL, *, mu=None, density=None, meshcat=None):
    """Runs a protocol on the best grasp of a planner's result.json.

    Returns:
        (ValidationResult, ShakeRig): the verdict and the rig (for its Meshcat recording).

    Raises:
        InputError: bad input (see :func:`drake_grasp.validate.inputs.read_result`).
    """
    from drake_grasp.objects import load_object
    from drake_grasp.validate.inputs import hand_of, planned_from_json, read_result

    resolve_protocol(protocol, mu=mu, density=density)  # bad flags before reading anything
    data = read_result(path)
    planned_mu = (data.get("params") or {}).get("mu")
    proto = resolve_protocol(protocol, mu=mu, density=density, planned_mu=planned_mu)
    desc = hand_of(data)
    grasp = planned_from_json(data, desc)
    obj = load_object(data["object"]["source"], scale=float(data["object"]["scale"]))
    from drake_grasp.validate.physics import ShakeRig

    rig = ShakeRig(desc, obj, proto, meshcat=meshcat)
    return rig.run(grasp, record=meshcat is not None), rig


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m drake_grasp.validate", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("result", metavar="DIR/result.json", help="a result.json of plan --out")
    p.add_argument("--protocol", default=DEFAULT_PROTOCOL, metavar="NAME",
                   help=f"one of {', '.join(PROTOCOL_NAMES)} (default %(default)s)")
    p.add_argument("--mu", type=finite_float, metavar="MU", help="friction coefficient (default: "
                   "the protocol's; the planned μ for gravity6 and push)")
    p.add_argument("--density", type=finite_float, metavar="RHO",
                   help="object density [kg/m³] (default: the protocol's)")
    p.add_argument("--out", metavar="FILE", help="where to write the validation JSON "
                   f"(default: {VALIDATION_JSON} beside the result)")
    p.add_argument("--meshcat", action="store_true", help="show the shake in Meshcat and "
                   f"write {VALIDATION_HTML}")
    p.add_argument("--json", action="store_true", help="print the validation JSON on stdout")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the CLI; returns the exit status."""
    from drake_grasp.results import check_output_dir, json_text, write_atomically

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    result_path = pathlib.Path(args.result)
    out = pathlib.Path(args.out) if args.out else result_path.parent / VALIDATION_JSON
    try:
        resolve_protocol(args.protocol, mu=args.mu, density=args.density)
        if out.is_dir():
            raise InputError(f"--out {str(out)!r} is a directory; give a file name")
        check_output_dir(out.parent)
        meshcat = None
        if args.meshcat:
            from drake_grasp.viz import start_meshcat

            meshcat = start_meshcat()
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        verdict, rig = validate_result(result_path, args.protocol, mu=args.mu,
                                       density=args.density, meshcat=meshcat)
    except InputError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except DrakeGraspError as exc:
        print(f"{parser.prog}: failed: {exc}", file=sys.stderr)
        return 1
    payload = verdict.to_json()
    payload["result"] = str(result_path)
    files = {out.name: lambda p: p.write_text(json_text(payload), encoding="utf-8")}
    if meshcat is not None:
        files[VALIDATION_HTML] = lambda p: p.write_text(meshcat.StaticHtml(), encoding="utf-8")
    write_atomically(out.parent, files)
    if args.json:
        sys.stdout.write(json_text(payload))
        print(verdict.summary(), file=sys.stderr)
    else:
        print(verdict.table())
    if meshcat is not None and sys.stdin.isatty():
        try:
            input("Meshcat is serving the shake; press Enter or Ctrl-C to quit. ")
        except (KeyboardInterrupt, EOFError):
            print(file=sys.stderr)
    return 0
