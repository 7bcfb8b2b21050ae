"""The figures and plots of ``docs/VEHICLES.md``: every vehicle type on the standard handling
tests, beside the published ranges for its class.

    python -m maya_mj.vehicle.handling_report [docs]

Writes ``vehicles_circle.png`` (ISO 4138: the road-wheel angle beyond Ackermann's against
the lateral acceleration), ``vehicles_step.png`` (ISO 7401: the yaw-rate response),
``vehicles_tyres.png`` (the Magic Formula against the paper's Unity curve) and the table
between the markers of ``VEHICLES.md``, all under the folder given (``docs``). Where
``commonroad-vehicle-models`` is installed (the ``dev`` extra), the step plot also shows
its multi-body model of a BMW 320i on the same step, as a reference that no one here wrote.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from maya_mj.record.files import write_atomic  # noqa: E402
from maya_mj.vehicle.dynamics import make_vehicle_step  # noqa: E402
from maya_mj.vehicle.fleet import pack_params, pack_tyre_curves  # noqa: E402
from maya_mj.vehicle.handling import STEP_LATERAL, STEP_SPEED, step_response  # noqa: E402
from maya_mj.vehicle.params import DrivingConditions, VehicleParams, load_vehicle  # noqa: E402
from maya_mj.vehicle.testdrive import run_maneuver  # noqa: E402

# A column is a vehicle type, or ``type:mjcf`` for its multibody vehicle in stock MuJoCo.
VEHICLES = ("car", "suv", "truck", "truck_empty", "car:mjcf")
# The manoeuvres the multibody vehicles run: the vehicle issue's comparison (braking, circle,
# step steer) and the skidpad; the rest need the slip model's gearbox and stability.
MULTIBODY_MANEUVERS = ("steady_circle", "step_steer", "brake", "skidpad")
BEGIN, END = "<!-- handling-report:begin -->", "<!-- handling-report:end -->"

# (figure, vehicle): the published range it is held to, from the vehicle issue's targets.
RANGES = {
    ("understeer_gradient_deg_per_g", "car"): (2.0, 4.0),
    ("understeer_gradient_deg_per_g", "suv"): (3.0, 5.0),
    ("characteristic_speed_kmh", "car"): (65.0, 100.0),
    ("yaw_rate_response_time_s", "car"): (0.2, 0.3),
    ("overshoot_pct", "car"): (5.0, 20.0),
    ("stopping_distance_m", "car"): (36.0, 42.0),
    ("peak_lateral_accel_g", "car"): (0.85, 0.95),
    ("lift_lateral_accel_g", "truck"): (0.35, 0.5),
}
ROWS = [
    ("accel", "t_0_100_kmh_s", "0-100 km/h, s"),
    ("accel", "top_speed_kmh", "top speed, km/h"),
    ("steady_circle", "understeer_gradient_deg_per_g", "understeer gradient, deg/g"),
    ("steady_circle", "characteristic_speed_kmh", "characteristic speed, km/h"),
    ("steady_circle", "roll_gradient_deg_per_g", "roll gradient, deg/g"),
    ("steady_circle", "max_lateral_accel_g", "steady-state limit at 100 km/h, g"),
    ("steady_circle", "limit", "what ends it"),
    ("step_steer", "yaw_rate_response_time_s", "ISO 7401 yaw-rate response time, s"),
    ("step_steer", "yaw_rate_peak_time_s", "ISO 7401 yaw-rate peak time, s"),
    ("step_steer", "overshoot_pct", "ISO 7401 overshoot, %"),
    ("step_steer", "yaw_rate_gain_1_s", "ISO 7401 yaw-rate gain, 1/s"),
    ("brake", "stopping_distance_m", "100-0 km/h, m"),
    ("skidpad", "peak_lateral_accel_g", "skidpad (40 m), g"),
    ("tip_over", "outcome", "ramp steer at 60 km/h ends in"),
    ("tip_over", "lift_lateral_accel_g", "inside wheels lift at, g"),
    ("tip_over", "static_stability_factor", "static stability factor"),
    ("sine_with_dwell", "max_yaw_rate_ratio_1_0_s", "FMVSS 126 yaw-rate ratio at 1.0 s"),
    ("sine_with_dwell", "passed", "FMVSS 126 passed (no stability control)"),
    ("double_lane_change", "max_entry_speed_kmh", "ISO 3888-2 highest clean entry, km/h"),
]


def _save(fig: plt.Figure, ax: plt.Axes, path: Path) -> None:
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cell(value: object, target: tuple[float, float] | None) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value.replace("_", "-")
    text = f"{value:.2f}" if abs(value) < 10 else f"{value:.1f}"
    if target is None:
        return text
    low, high = target
    return f"{text} {'✓' if low <= value <= high else '✗'} ({low:g}-{high:g})"


def column_params(name: str) -> VehicleParams:
    """The vehicle of a column: ``type`` or ``type:mjcf``."""
    kind, _, model = name.partition(":")
    if model not in ("", "mjcf"):
        raise ValueError(f"report column {name!r}: write a vehicle type, or type:mjcf")
    params = load_vehicle(kind)
    params.model = model or params.model
    return params


def column_label(name: str) -> str:
    return name.replace(":mjcf", ", stock MuJoCo")


def run_all(vehicles: tuple[str, ...] = VEHICLES) -> dict[str, dict[str, dict]]:
    """Every manoeuvre of the table for every vehicle: ``results[vehicle][maneuver]``."""
    results: dict[str, dict[str, dict]] = {}
    for name in vehicles:
        params, conditions = column_params(name), DrivingConditions()
        results[name] = {}
        for maneuver in dict.fromkeys(m for m, _, _ in ROWS):
            if params.model == "mjcf" and maneuver not in MULTIBODY_MANEUVERS:
                results[name][maneuver] = {}
                continue
            results[name][maneuver] = run_maneuver(maneuver, params, conditions)[0]
            print(f"{name}: {maneuver} done", file=sys.stderr)
    return results


def table(results: dict[str, dict[str, dict]]) -> str:
    names = list(results)
    lines = [
        "| figure | " + " | ".join(column_label(n) for n in names) + " |",
        "| --- | " + " | ".join("---:" for _ in names) + " |",
    ]
    for maneuver, key, label in ROWS:
        cells = [_cell(results[n][maneuver].get(key), RANGES.get((key, n))) for n in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _reference_step(angle_deg_hint: float = 1.2) -> tuple[np.ndarray, np.ndarray] | None:
    """CommonRoad's multi-body BMW 320i on the ISO 7401 step: its steering turned at its
    rate limit (0.4 rad/s) to the angle of 4 m/s², the speed held."""
    try:
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb
    except ImportError:
        return None
    p, dt, speed = parameters_vehicle2(), 1e-3, STEP_SPEED

    def run(delta: float) -> np.ndarray:
        x = np.array(init_mb([0, 0, 0, speed, 0, 0, 0], p), float)
        rows = []
        for k in range(int(4.0 / dt)):
            u = [float(np.clip((delta - x[2]) / dt, -0.4, 0.4)), 2.0 * (speed - x[3])]

            def f(state: np.ndarray, u: list = u) -> np.ndarray:
                return np.array(vehicle_dynamics_mb(list(state), u, p))

            k1 = f(x)
            k2 = f(x + dt / 2 * k1)
            k3 = f(x + dt / 2 * k2)
            k4 = f(x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            rows.append(((k + 1) * dt, x[2], x[5], x[3] * x[5]))
        return np.asarray(rows)

    delta = math.radians(angle_deg_hint)
    for _ in range(2):
        rows = run(delta)
        delta *= STEP_LATERAL / rows[rows[:, 0] > 3.0, 3].mean()
    rows = run(delta)
    t50 = rows[np.argmax(rows[:, 1] >= 0.5 * delta), 0]
    return rows[:, 0] - t50, rows[:, 2]


def plot_step(results: dict[str, dict[str, dict]], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in results:
        angle = math.radians(results[name]["step_steer"]["road_wheel_angle_deg"])
        _, _, t, yaw = step_response(column_params(name), DrivingConditions(), STEP_SPEED, angle)
        steady = yaw[t > t[-1] - 1.0].mean()
        ax.plot(t, yaw / steady, label=column_label(name))
    reference = _reference_step()
    if reference is not None:
        t, yaw = reference
        ax.plot(t, yaw / yaw[t > t[-1] - 1.0].mean(), "k--", label="BMW 320i (CommonRoad MB)")
    ax.axvspan(0.2, 0.3, color="0.9", label="published response times, cars")
    ax.axhline(0.9, color="0.6", lw=0.8)
    ax.set(xlim=(-0.2, 2.0), ylim=(0, 1.35), xlabel="s after 50 % of the steering",
           ylabel="yaw rate / steady yaw rate",
           title="ISO 7401 step steer, 80 km/h, 4 m/s²")  # fmt: skip
    _save(fig, ax, path)


def plot_circle(results: dict[str, dict[str, dict]], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in results:
        circle = results[name]["steady_circle"]
        p = column_params(name)
        a = np.array([q["lateral_accel_g"] for q in circle["points"]])
        speed = circle["speed_kmh"] / 3.6
        ackermann = np.degrees(p.geometry.wheelbase * a * 9.81 / speed**2)
        steer = np.array([q["steer_angle_deg"] for q in circle["points"]])
        ax.plot(a, steer - ackermann, "o-", ms=3, label=column_label(name))
    for gradient in (2.0, 4.0):
        ax.plot([0, 1], [0, gradient], color="0.75", lw=0.8)
    ax.text(0.55, 2.3, "2-4 deg/g: road cars", color="0.5", fontsize=8)
    ax.set(xlabel="lateral acceleration, g", ylabel="road-wheel angle beyond Ackermann, deg",
           title="ISO 4138, constant speed 100 km/h")  # fmt: skip
    _save(fig, ax, path)


def plot_tyres(path: Path) -> None:
    """The car's front tyre at its nominal load: Magic Formula against the Unity curve."""
    car = load_vehicle("car")
    unity_car = load_vehicle("car")
    unity_car.tire.model = "unity"
    kernels = make_vehicle_step(np)
    slips = np.linspace(0.0, 0.5, 200)
    load = car.tire.front.nominal_load
    fig, ax = plt.subplots(figsize=(7, 4))
    p, curves = pack_params([car]), pack_tyre_curves([car])
    for scale, style in ((1.0, "-"), (1.8, ":"), (0.4, "--")):
        fz = scale * load
        lateral = [kernels.magic_formula(0.0, s, fz, p, curves, 0, 0, 1.0)[1] / fz for s in slips]
        ax.plot(np.degrees(np.arctan(slips)), lateral, "C0" + style,
                label=f"Magic Formula, {scale:g} × nominal load")  # fmt: skip
    curve = pack_params([unity_car]).sideways_curve
    unity = [float(kernels.friction_curve(s, curve, 0)) for s in slips]
    ax.plot(np.degrees(np.arctan(slips)), unity, "C3", label="Unity curve (the paper's)")
    ax.set(xlabel="slip angle, deg", ylabel="lateral force / load",
           title="The car's front tyre, pure side slip")  # fmt: skip
    _save(fig, ax, path)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else "docs")
    out.mkdir(parents=True, exist_ok=True)
    results = run_all()
    plot_circle(results, out / "vehicles_circle.png")
    plot_step(results, out / "vehicles_step.png")
    plot_tyres(out / "vehicles_tyres.png")
    doc = out / "VEHICLES.md"
    text = doc.read_text() if doc.is_file() else f"# Vehicles\n\n{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        text = text.rstrip() + f"\n\n{BEGIN}\n{END}\n"
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    write_atomic(doc, f"{head}{BEGIN}\n{table(results)}\n{END}{tail}".encode())
    print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
