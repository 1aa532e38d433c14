"""``simulate --model full_car``: one offline run of the whole vehicle, per corner and body.

The car (``physics.car``) on two coherent tracks (``physics.tracks``), each corner the Table 3
DVA design by default (``--design``, ``--params`` as for the quarter car; ``car.*`` keys of the
params file set the body, e.g. ``car.pitch_inertia: 2200``); a semi-active law runs beside
the passive car on the same road and reports its improvement, as the quarter car's does.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, replace
from typing import Any

from iwm_core import paper
from iwm_core.cli.car_report import BODY, car_improvements, car_lines
from iwm_core.cli.common import jsonable
from iwm_core.control.car_modal import CAR_LAWS, MODAL_GAIN_NAMES, modal_gains
from iwm_core.control.gains import default_gains_file, load_gains
from iwm_core.control.law_ids import GAIN_NAMES
from iwm_core.errors import ConfigError, SimulationError
from iwm_core.physics.car import CORNERS
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.physics.parameters import read_flat_overrides
from iwm_core.physics.tracks import drive_tracks
from iwm_core.sim.car_scenario import car_for_law
from iwm_core.sim.car_simulation import CarConfig, CarRunResult, run_car
from iwm_core.sim.scenario import Scenario
from iwm_core.sim.simulation import segments_for

__all__ = ["run_full_car"]

UNITS = {"SMA": "m/s^2", "TD": "m", "SD": "m", "MGD": "m", "heave_acc": "m/s^2", "pitch_acc": "rad/s^2",
         "roll_acc": "rad/s^2", "seat_acc": "m/s^2"}


def _config(args: argparse.Namespace) -> tuple[CarConfig, Scenario]:
    corner_model = args.corner
    if args.design == "table3" and corner_model != "dva":
        raise ConfigError("--design table3: the paper's Table 3 optimum is of the dva model")
    from_file = read_flat_overrides(args.params) if args.params else {}
    overrides = {**(paper.TABLE3 if args.design == "table3" else {}), **from_file}
    scenario = Scenario(model=corner_model, road=args.road, speed_kmh=args.speed, duration=args.duration,
                        seed=args.seed, dt=args.dt, radial_force=not args.no_radial_force)
    return car_for_law(scenario, overrides, args.controller), scenario


def _block(result: CarRunResult) -> dict[str, Any]:
    return {"corners": {c: {o: result.rms(f"{c}.{o}") for o in OUTPUT_NAMES} for c in CORNERS},
            "body": {b: result.rms(b) for b in BODY}, "comfort": result.comfort().as_dict()}


def _table(data: dict[str, Any]) -> str:
    lines = [f"full car ({data['corner_model']} corners, design {data['design']}), road {data['road']}, "
             f"{data['speed_kmh']:g} km/h, seed {data['seed']}, law {data['controller']}, "
             f"radial force {'on' if data['radial_force'] else 'off'}"]
    runs = [("passive", data["passive"])] + ([(data["controller"], data["controlled"])]
                                              if "controlled" in data else [])
    for label, block in runs:
        lines.append(f"{label}:")
        lines += car_lines(block, block.get("improvement_percent"))
    return "\n".join(lines)


def run_full_car(args: argparse.Namespace) -> int:
    """``simulate``'s run for ``--model full_car`` (its parsed arguments)."""
    if args.controller not in CAR_LAWS:
        raise ConfigError(f"--controller {args.controller}: the full car runs {', '.join(CAR_LAWS)}")
    if args.out is not None or args.window is not None:
        raise ConfigError("--out/--window: not written for the full car yet; use --json")
    car, scenario = _config(args)
    drive = scenario.drive()
    geometry = car.geometry
    tracks = drive_tracks(drive, scenario.speed, seed=scenario.seed, track=geometry.track,
                          wheelbase=geometry.wheelbase)
    segments = segments_for(drive, scenario.dt)
    gains_set = load_gains(args.gains or default_gains_file(
        "hybrid" if args.controller == "modal-skyhook" else args.controller))
    gains = gains_set.vector()
    passive_car = replace(car, corners=tuple(replace(c, limits=None, actuation="semi-active")
                                             for c in car.corners))  # type: ignore[arg-type]
    base = run_car(passive_car, tracks, scenario.total_duration, segments)
    data: dict[str, Any] = {
        "model": "full_car", "corner_model": scenario.model, "road": scenario.road, "speed_kmh": scenario.speed_kmh,
        "seed": scenario.seed, "dt_s": scenario.dt, "radial_force": scenario.radial_force,
        "design": args.design + (f" + {args.params}" if args.params else ""), "controller": args.controller,
        "geometry": asdict(geometry), "units": UNITS, "passive": _block(base)}
    results = [base]
    if args.controller != "passive":
        controlled = run_car(car, tracks, scenario.total_duration, segments, args.controller, gains)
        data["controlled"] = _block(controlled)
        data["controlled"]["improvement_percent"] = car_improvements(data["passive"], data["controlled"])
        data["gains"] = dict(zip(GAIN_NAMES, gains))
        if args.controller == "modal-skyhook":
            data["gains"] |= dict(zip(MODAL_GAIN_NAMES, modal_gains(gains[2], geometry.corner_positions())))
        results.append(controlled)
    data["status"] = ["ok" if r.status == 0 else "failed" for r in results]
    print(json.dumps(jsonable(data), indent=2) if args.json else _table(data))
    failed = [r for r in results if r.status != 0]
    if failed:
        raise SimulationError(f"the car run stopped at t = {(failed[0].steps_done - 1) * scenario.dt:.3f} s "
                              f"(status {failed[0].status}); results up to then are not scored")
    return 0

