"""snare from Python: run a scene, or step a simulation and read its state as numpy arrays.

    import snare
    run = snare.run("scenes/pendulum.ron")           # a path, a RON string or a dict
    run.summary["status"], run.series["time"]         # the summary as a dict, columns as arrays
    run.frame                                         # the series as a pandas DataFrame

    sim = snare.Simulation("scenes/paper_capture.ron", set={"solver.duration": 0.3})
    sim.run_until(0.26)
    sim.threads()[0].points, sim.spheres().position   # (n, 3) arrays

A scene is what `snare run` reads (docs/scenes.md): a path to a RON or JSON file, the RON text
of a `Scene(...)`, the JSON text of one, or a dict of the JSON form. `set` changes fields by their paths before the
scene is validated, as `snare run --set` does. A scene that cannot run raises `SceneError`
(its `fields` name each invalid field's path and what is allowed; a syntax error has `line`
and `column`); a run that stops (a blow-up, Newton failing) raises `RunError`, whose `summary`
is the part that ran; a file that cannot be read is an `OSError`.
"""

import json
import os
from dataclasses import dataclass

import numpy as np

from . import _snare

__version__ = _snare.__version__
__all__ = ["run", "Simulation", "Run", "Thread", "Spheres", "Bullets", "Bodies", "SceneError", "RunError", "UsageError"]


class SceneError(ValueError):
    """A scene that cannot run as written. `fields`: `(path, message)` of every invalid field;
    `line`, `column`: a syntax error's place (else None)."""

    def __init__(self, message, fields=(), line=None, column=None):
        super().__init__(message)
        self.fields = list(fields)
        self.line, self.column = line, column


class RunError(RuntimeError):
    """A run that stopped before its end; `summary` is the summary of the part that ran."""

    def __init__(self, message, summary):
        super().__init__(message)
        self.summary = summary


class UsageError(RuntimeError):
    """A call the simulation's state does not allow (a run that is over, a NaN time)."""


def _raise(e):
    """The package's exception for an extension's one."""
    if isinstance(e, _snare.SceneError):
        message, fields, line, column = e.args
        return SceneError(message, fields, line, column)
    if isinstance(e, _snare.RunError):
        message, summary = e.args
        return RunError(message, json.loads(summary))
    return UsageError(*e.args)


def _call(f, *args):
    try:
        return f(*args)
    except (_snare.SceneError, _snare.RunError, _snare.UsageError) as e:
        raise _raise(e) from None


def _settings(set):
    """`set` (field path -> value) as the `(path, value)` text pairs `snare run --set` takes:
    a string as written (a JSON value or a bare variant name), anything else as JSON."""
    return [(path, v if isinstance(v, str) else json.dumps(v)) for path, v in (set or {}).items()]


def _build(scene, set):
    sets = _settings(set)
    json_text = isinstance(scene, str) and scene.lstrip().startswith("{")
    if isinstance(scene, os.PathLike) or (isinstance(scene, str) and "Scene(" not in scene and not json_text):
        return _call(_snare.Sim.from_file, os.fspath(scene), sets)
    if isinstance(scene, dict) or json_text:
        text = json.dumps(scene) if isinstance(scene, dict) else scene
        return _call(_snare.Sim.from_text, text, "scene", True, sets)
    if isinstance(scene, str):
        return _call(_snare.Sim.from_text, scene, "scene", False, sets)
    raise UsageError(f"a scene is a path, RON text or a dict, not {type(scene).__name__}")


def _columns(header, flat):
    """Column name (without its unit) -> array; the units in `units`."""
    names = [h.split(" [")[0] for h in header]
    rows = np.asarray(flat, dtype=float).reshape(-1, len(header)) if header else np.zeros((0, 0))
    return {n: rows[:, i].copy() for i, n in enumerate(names)}, dict(zip(names, header))


@dataclass
class Run:
    """A finished run: `summary` (the `summary.json` dict) and `series` (column -> array;
    `units[column]` is the column's header with its unit)."""

    summary: dict
    series: dict
    units: dict

    @property
    def frame(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        import pandas

        return pandas.DataFrame(self.series)


@dataclass
class Thread:
    """A thread now: its node positions, shape (n, 3), and its elements' mid-element tension (N)."""

    points: np.ndarray
    tension: np.ndarray


@dataclass
class Spheres:
    """The debris spheres now: `id`, `radius` (n,), `position` and `velocity` (n, 3)."""

    id: np.ndarray
    radius: np.ndarray
    position: np.ndarray
    velocity: np.ndarray


@dataclass
class Bullets:
    """The bullets now: `position` and `velocity`, shape (n, 3)."""

    position: np.ndarray
    velocity: np.ndarray


@dataclass
class Bodies:
    """The rigid bodies now, (n, 3) each: `center` of mass and its `velocity`, the shape's
    `origin`, `angular_velocity` and `angular_momentum` (world frame); `orientation` (n, 4), the
    unit quaternion `[x, y, z, w]` from the shape's axes to the world's (a shape point `y` is
    at `orientation·y + origin`)."""

    center: np.ndarray
    velocity: np.ndarray
    origin: np.ndarray
    angular_velocity: np.ndarray
    angular_momentum: np.ndarray
    orientation: np.ndarray


@dataclass
class Tether:
    """The tether now: the chaser's `position` and `velocity`, the `knot` (3,), its `tension` (N),
    `length` from chaser to knot and `paid_out` rest length (m)."""

    position: np.ndarray
    velocity: np.ndarray
    knot: np.ndarray
    tension: float
    length: float
    paid_out: float


def _xyz(flat):
    return np.asarray(flat, dtype=float).reshape(-1, 3)


class Simulation:
    """A scene built and ready to run: run it whole or in pieces (the pieces give the whole run's
    results to the bit) and read its state between them."""

    def __init__(self, scene, set=None):
        self._sim = _build(scene, set)
        self.summary = None

    def run(self):
        """Run to the end; the summary dict (also `self.summary`)."""
        self.summary = json.loads(_call(self._sim.run))
        return self.summary

    def run_until(self, t):
        """Run until simulated time `t` (s) and pause; the summary so far."""
        self.summary = json.loads(_call(self._sim.run_until, float(t)))
        return self.summary

    def step(self, steps=1):
        """Run `steps` more steps and pause; the summary so far."""
        self.summary = json.loads(_call(self._sim.advance, int(steps)))
        return self.summary

    @property
    def time(self):
        """Simulated time now (s)."""
        return self._sim.time()

    @property
    def series(self):
        """The time series so far: column -> array."""
        return _columns(*self._sim.series())[0]

    def threads(self):
        """Every thread now, in the scene's order (a net's after the straight ones)."""
        return [Thread(_xyz(p), np.asarray(t, dtype=float)) for p, t in self._sim.threads()]

    def spheres(self):
        """The debris spheres now."""
        ids, radii, position, velocity = self._sim.spheres()
        return Spheres(np.asarray(ids, dtype=np.uint64), np.asarray(radii, dtype=float), _xyz(position), _xyz(velocity))

    def bullets(self):
        """The bullets now."""
        return Bullets(*(_xyz(x) for x in self._sim.bullets()))

    def bodies(self):
        """The rigid bodies now (none without `rigid`)."""
        *vectors, orientation = self._sim.bodies()
        return Bodies(*(_xyz(x) for x in vectors), np.asarray(orientation, dtype=float).reshape(-1, 4))

    def tether(self):
        """The tether now, or None in a scene without one."""
        t = self._sim.tether()
        if t is None:
            return None
        position, velocity, knot, tension, length, paid_out = t
        return Tether(*(np.asarray(x, dtype=float) for x in (position, velocity, knot)), tension, length, paid_out)

    def captured(self):
        """Whether the net holds each sphere now (a bool array; empty without net and debris)."""
        return np.asarray(self._sim.captured(), dtype=bool)


def run(scene, set=None):
    """Run `scene` (a path, RON text or a dict; `set`: field path -> value) to its end."""
    sim = Simulation(scene, set)
    summary = sim.run()
    series, units = _columns(*sim._sim.series())
    return Run(summary, series, units)
