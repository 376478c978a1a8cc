"""``gearcad load TEMPLATE``: load sharing, torsional stiffness and lost motion, efficiency and
flexspline stress of one design ([load] and [material] template keys), as a summary, JSON and
a figure."""

from __future__ import annotations

import argparse

from gearcad.cli import count


def number_list(text: str) -> list[float]:
    """Comma-separated numbers (their range is checked by the load model, under the flag)."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of "
                                         f"numbers") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--torque", type=number_list, metavar="NM,...",
                   help="output torques, N m (default 10, 25, 50, 75 and 100 %% of [load] "
                        "rated_torque_Nm)")
    p.add_argument("--speed", type=number_list, metavar="RPM,...",
                   help="input (WG) speeds, rpm (default 500,1000,2000,3500)")
    p.add_argument("--angles", type=count(1, 10000), metavar="N",
                   help="WG angles of the load-sharing solve (template [load] wg_angles)")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the CS design")
    p.add_argument("--samples", type=count(11, 200000), default=601, metavar="N",
                   help="profile samples of the conjugate analysis")
    p.add_argument("--json", metavar="PATH", help="write the loaded data as JSON")
    p.add_argument("--plot", metavar="PATH", help="figure: twist curve, load per tooth, "
                                                 "efficiency, stress (PNG)")


def run(args) -> int:
    from gearcad import api
    from gearcad.engineering.load import (check_speeds, check_torques, load_inputs,
                                          loaded_section, plot_loaded, summary_text)
    from gearcad.files import outputs
    from gearcad.files.templates import load_design
    from gearcad.solids.dims import part_dims

    design = load_design(args.template)
    analysis = api.analyze(design, args.principle, "envelope", args.samples)
    inputs = load_inputs(design, part_dims(design, analysis))   # bad flags fail before the work
    if args.torque is not None:
        check_torques(args.torque, inputs)
    if args.speed is not None:
        check_speeds(args.speed)
    result = api.load(analysis, args.torque, args.speed, args.angles)
    print(summary_text(result))
    if args.json:
        outputs.write_json(args.json, loaded_section(result))
        print(f"wrote {args.json}")
    if args.plot:
        plot_loaded(result, args.plot)
        print(f"wrote {args.plot}")
    return 0
