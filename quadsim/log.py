"""An engagement's history: one row per control step, and its CSV form.

Shapes are time-first for one run, ``(T, ...)``; a batch keeps ``(N, T, ...)`` and slices runs out.
Columns of the trajectory CSV (a header line, then one row per control step):

    t, x, y, z, vx, vy, vz, phi, theta, psi, xT, yT, zT, omega1, omega2, omega3, omega4,
    qw, qx, qy, qz, p, q, r, vxT, vyT, vzT, yawT, vcx, vcy, vcz, xI, yI, zI, miss, rot1, rot2, rot3, rot4,
    wind_x, wind_y, wind_z, fx, fy, fz, tx, ty, tz

Units: s, m, m/s, rad, rad/s. (x, y, z) is point C, (xT, yT, zT) point T, all in the world frame;
(p, q, r) are body rates; omega1..4 are signed rotor speeds (sign(Omega^2) sqrt|Omega^2|); (vcx, vcy,
vcz) the guidance command; (xI, yI, zI) LHG's predicted intercept point (NaN for other laws); rot1..4
the rotors' angles about their axes (for rendering); yawT the platform's heading; (wind_x, wind_y,
wind_z) the wind at the vehicle (world, m/s); (fx, fy, fz, tx, ty, tz) the force (N) and torque (N m)
applied to the vehicle over the period, world frame (xfrc_applied: the disturbance plus the wind's
share of the drag; NaN on the last row, where no period follows).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from quadsim.layout import LOG_COLUMNS

# CSV column name -> (Trajectory field, component)
_COLUMNS: list[tuple[str, str, int | None]] = [
    ("t", "t", None),
    *[(c, "pos", i) for i, c in enumerate(("x", "y", "z"))],
    *[(c, "vel", i) for i, c in enumerate(("vx", "vy", "vz"))],
    *[(c, "euler", i) for i, c in enumerate(("phi", "theta", "psi"))],
    *[(c, "pos_T", i) for i, c in enumerate(("xT", "yT", "zT"))],
    *[(f"omega{j + 1}", "omega_rotor", j) for j in range(4)],
    *[(c, "quat", i) for i, c in enumerate(("qw", "qx", "qy", "qz"))],
    *[(c, "omega_b", i) for i, c in enumerate(("p", "q", "r"))],
    *[(c, "vel_T", i) for i, c in enumerate(("vxT", "vyT", "vzT"))],
    ("yawT", "yaw_T", None),
    *[(c, "v_cmd", i) for i, c in enumerate(("vcx", "vcy", "vcz"))],
    *[(c, "intercept", i) for i, c in enumerate(("xI", "yI", "zI"))],
    ("miss", "miss", None),
    *[(f"rot{j + 1}", "rotor_angle", j) for j in range(4)],
    *[(c, "wind", i) for i, c in enumerate(("wind_x", "wind_y", "wind_z"))],
    *[(c, "wrench", i) for i, c in enumerate(("fx", "fy", "fz", "tx", "ty", "tz"))],
]
CSV_COLUMNS = [c for c, _, _ in _COLUMNS]
# The kernel writes its log rows in quadsim.layout.LOG, whose names are these columns in this order.
if tuple(CSV_COLUMNS) != LOG_COLUMNS:  # pragma: no cover - a layout edit without this table's
    raise ImportError(f"quadsim.log columns {CSV_COLUMNS} differ from quadsim.layout.LOG_COLUMNS {LOG_COLUMNS}")


@dataclass(frozen=True, slots=True)
class Trajectory:
    """One run's logged history, (T, ...) arrays in SI units (module docstring).

    Example
    -------
    >>> import quadsim
    >>> traj = quadsim.run(quadsim.build_config({"sim.t_max_s": 0.5})).traj
    >>> traj.pos.shape, float(traj.t[1])
    ((501, 3), 0.001)
    """

    t: np.ndarray  # (T,) s
    pos: np.ndarray  # (T, 3) m, point C, world
    vel: np.ndarray  # (T, 3) m/s, world
    euler: np.ndarray  # (T, 3) rad, (phi, theta, psi) 3-2-1
    pos_T: np.ndarray  # (T, 3) m, point T, world
    omega_rotor: np.ndarray  # (T, 4) rad/s, signed
    quat: np.ndarray  # (T, 4) [w, x, y, z]
    omega_b: np.ndarray  # (T, 3) rad/s, body rates
    vel_T: np.ndarray  # (T, 3) m/s
    yaw_T: np.ndarray  # (T,) rad
    v_cmd: np.ndarray  # (T, 3) m/s, world
    intercept: np.ndarray  # (T, 3) m, NaN unless LHG
    miss: np.ndarray  # (T,) m, |C - T|
    rotor_angle: np.ndarray  # (T, 4) rad
    wind: np.ndarray | None = None  # (T, 3) m/s, world: the wind at the vehicle (zeros when not given)
    wrench: np.ndarray | None = None  # (T, 6) N, N m, world: the applied force and torque of the period
    # (xfrc_applied: the disturbance plus the wind's share of the drag; NaN at the last row, zeros when not given)

    def __post_init__(self) -> None:
        if self.wind is None:
            object.__setattr__(self, "wind", np.zeros((self.t.shape[0], 3)))
        if self.wrench is None:
            object.__setattr__(self, "wrench", np.zeros((self.t.shape[0], 6)))

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def sliced(self, n: int) -> Trajectory:
        """The first n rows."""
        return Trajectory(**{f.name: getattr(self, f.name)[:n] for f in fields(self)})

    def table(self) -> np.ndarray:
        """(T, len(CSV_COLUMNS)) array in CSV column order."""
        cols = []
        for _, name, comp in _COLUMNS:
            a = getattr(self, name)
            cols.append(a if comp is None else a[:, comp])
        return np.column_stack(cols)


def save_csv(traj: Trajectory, path: str | Path) -> None:
    """Write the trajectory CSV (header + one row per control step); round-trips to 17 digits.

    Written atomically (:func:`quadsim.atomic.atomic_write`): a failure (a full disk, an interrupt)
    leaves an older file at ``path`` as it was and no temporary. Missing parent folders are made.
    """
    from quadsim.atomic import atomic_write

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = traj.table()
    with atomic_write(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for row in data:
            w.writerow([repr(float(v)) for v in row])


def load_csv(path: str | Path) -> Trajectory:
    """Read a trajectory CSV written by :func:`save_csv` (extra columns are ignored).

    Raises ValueError naming the first missing column.
    """
    path = Path(path)
    with path.open(newline="") as f:
        header = next(csv.reader(f), [])
    missing = [c for c in CSV_COLUMNS[:17] if c not in header]
    if missing:
        raise ValueError(f"{path}: not a quadsim trajectory CSV (no column {missing[0]!r})")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    col = {c: data[:, header.index(c)] if c in header else None for c in CSV_COLUMNS}
    n = data.shape[0]

    def get(names: list[str], fill: float = np.nan) -> np.ndarray:
        return np.column_stack([col[c] if col[c] is not None else np.full(n, fill) for c in names])

    t = col["t"]
    pos = get(["x", "y", "z"])
    euler = get(["phi", "theta", "psi"])
    if col["qw"] is None:
        from quadsim.frames import quat_from_euler321

        quat = quat_from_euler321(euler)
    else:
        quat = get(["qw", "qx", "qy", "qz"])
    pos_T = get(["xT", "yT", "zT"])
    return Trajectory(
        t=t, pos=pos, vel=get(["vx", "vy", "vz"]), euler=euler, pos_T=pos_T,
        omega_rotor=get([f"omega{j}" for j in range(1, 5)]), quat=quat,
        omega_b=get(["p", "q", "r"], 0.0), vel_T=get(["vxT", "vyT", "vzT"], 0.0),
        yaw_T=col["yawT"] if col["yawT"] is not None else np.zeros(n),
        v_cmd=get(["vcx", "vcy", "vcz"]), intercept=get(["xI", "yI", "zI"]),
        miss=col["miss"] if col["miss"] is not None else np.linalg.norm(pos - pos_T, axis=1),
        rotor_angle=get([f"rot{j}" for j in range(1, 5)], 0.0),
        wind=get(["wind_x", "wind_y", "wind_z"], 0.0), wrench=get(["fx", "fy", "fz", "tx", "ty", "tz"], 0.0),
    )


def from_table(data: np.ndarray) -> Trajectory:
    """A Trajectory from a (T, len(CSV_COLUMNS)) array in CSV column order."""
    col = {c: data[:, i] for i, c in enumerate(CSV_COLUMNS)}

    def get(names: list[str]) -> np.ndarray:
        return np.column_stack([col[c] for c in names])

    return Trajectory(
        t=col["t"], pos=get(["x", "y", "z"]), vel=get(["vx", "vy", "vz"]),
        euler=get(["phi", "theta", "psi"]), pos_T=get(["xT", "yT", "zT"]),
        omega_rotor=get([f"omega{j}" for j in range(1, 5)]), quat=get(["qw", "qx", "qy", "qz"]),
        omega_b=get(["p", "q", "r"]), vel_T=get(["vxT", "vyT", "vzT"]), yaw_T=col["yawT"],
        v_cmd=get(["vcx", "vcy", "vcz"]), intercept=get(["xI", "yI", "zI"]), miss=col["miss"],
        rotor_angle=get([f"rot{j}" for j in range(1, 5)]), wind=get(["wind_x", "wind_y", "wind_z"]),
        wrench=get(["fx", "fy", "fz", "tx", "ty", "tz"]),
    )
