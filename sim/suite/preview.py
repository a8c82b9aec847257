"""The look-ahead road sensor (``preview`` of the config, docs/preview.md): the road ahead of each wheel.

A scan is N + 1 samples of the road on the wheel's own track, from under the
wheel out to ``range_m`` ahead, one sample per control period of travel
(spacing v T; N = round(range_m / (v T))). A wheel's road is a function of time
(``sim.roads``), so sample j of the scan taken at step k is W(T (k + j)): the
height the wheel meets j periods after the scan, if it keeps its speed.

What reaches the controller, once a control period:

- the scan taken ``delay_s`` = d periods earlier, each sample with Gaussian noise
  of ``noise_std_m`` (drawn when it is delivered);
- with probability ``dropout`` that period's scan is lost and the last delivered
  one is kept (a uniform number per sensor and period, drawn first);
- before the first scan arrives (the first d periods), the level road the bus stood
  on (W = 0: every road here starts level);
- on a bus with ``rear: wheelbase``, a rear wheel has no sensor: it gets the front
  wheel's latest delivered scan of its track taken at least m = round(wheelbase / (v T))
  periods earlier (what the front sensor saw of the road the rear wheel now meets, with its
  noise and dropouts; samples up to v T / 2 off the rear wheel's points, the
  rounding of m); until the first such scan exists, the level road;
- with ``rear: both``, a rear wheel has its own sensor as well, and gets the two scans
  fused: each re-registered to now by its age, averaged where both reach (independent
  noise: its variance halves), the one that reaches where the other does not; age 0.

Observation keys (added after the other sensors', whose noise is drawn first):

- ``road_preview``: the delivered scan, m: shape (N + 1,) on the quarter bus,
  (corners, N + 1) on a bus;
- ``road_preview_age_s``: how old it is, s: its sample j is the height the wheel
  meets j - age / T periods from now (d T when nothing was lost; 0-d or (corners,)).

All random numbers come from the task's random state, so the same seed gives the same scans.
"""

from __future__ import annotations

import collections

import numpy as np

from sim.errors import ConfigError

OBSERVATIONS = collections.OrderedDict(
    road_preview="W ahead of the wheel, m: N + 1 samples one control period of travel apart, from under it",
    road_preview_age_s="age of that scan, s: sample j is met j - age / T periods from now",
)
MAX_SAMPLES = 5000  # N: a scan is drawn and stored every period; the preview LQR's gains grow with it

# Each road's speed key: a road without one (the rig: no travel) has no "ahead". The sine and the chirp are
# functions of time laid on the road at their speed_m_s: ahead by d is W(t + d / speed).
_SPEED_KEYS = {"step": "step", "bump": "bump", "iso": "iso", "sine": "sine", "chirp": "chirp", "bumps": "bumps",
               "csv": "csv", "pothole": "pothole", "kerb": "kerb"}


def _error(config, message: str) -> ConfigError:
    """``message`` (it starts with the dotted key) blamed on the --set option or file that gave the key."""
    from sim.config import blame_option

    return blame_option(ConfigError(message), config.overrides, config.source)


def enabled(config) -> bool:
    """Whether the config fits the sensor (``preview.range_m`` > 0)."""
    return config.preview.range_m > 0


def speed_m_s(config, road_name: str) -> float:
    """The forward speed of ``road_name``, m/s (ConfigError when the road has none)."""
    if road_name not in _SPEED_KEYS:
        raise _error(config, f"preview.range_m: {config.preview.range_m!r} m needs a road crossed at a speed; the "
                             f"{road_name} road has none (preview runs on: {', '.join(_SPEED_KEYS)})")
    return float(getattr(config.roads, _SPEED_KEYS[road_name]).speed_m_s)


def sample_count(config, road_name: str, vehicle: str | None = None) -> int:
    """N of the module text (0 when the sensor is off); checks the range against the road.

    Raises:
        ConfigError: one line: a road without a speed, a range shorter than one sample or
            with too many, or one that looks past the end of the road at the end of the run.
    """
    if not enabled(config):
        return 0
    range_m, period = config.preview.range_m, config.simulation.control_period_s
    speed = speed_m_s(config, road_name)
    spacing = speed * period
    n = round(range_m / spacing)
    where = f"preview.range_m: {range_m!r} m"
    if n < 1:
        raise _error(config, f"{where} is shorter than one sample, the travel of one control period "
                          f"({spacing:g} m at {speed:g} m/s); make it at least that, or 0 for no sensor")
    if n > MAX_SAMPLES:
        raise _error(config, f"{where} holds {n} samples of {spacing:g} m; allowed: at most {MAX_SAMPLES}")
    _check_reach(config, road_name, speed, n * spacing, where, vehicle or config.run.vehicle)
    delay, duration = config.preview.delay_s, config.simulation.duration_s
    if delay >= duration:  # the first scan would arrive after the run: a preview run without preview
        raise _error(config, f"preview.delay_s: {delay!r} s is at or after the end of the run (simulation.duration_s "
                             f"{duration:g} s): no scan would reach the controller; allowed: a delay shorter than the run")
    return n


def _check_reach(config, road_name: str, speed: float, reach_m: float, where: str, vehicle: str) -> None:
    """A scan at the end of the run must stay on the road: the ISO profile, the CSV rows."""
    driven = speed * config.simulation.duration_s
    if road_name == "iso":
        from sim.roads.iso8608 import road_length_m

        iso = config.roads.iso
        length = road_length_m(speed, config.simulation.duration_s, iso.fade_in_m, iso.n_min_cycles_m, iso.length_m)
        end, fix = length, f"make roads.iso.length_m at least {driven + reach_m:g} m"
    elif road_name == "csv":
        from sim.config import resolve_path
        from sim.roads.profiles import read_profile_csv

        csv = config.roads.csv
        path = resolve_path(csv.two_track_path if vehicle == "full_bus" else csv.path)
        distances = None
        for columns in ((("distance_m", "left_m", "right_m"),) if vehicle == "full_bus" else ()) + (
                ("distance_m", "height_m"),):
            try:
                distances, _ = read_profile_csv(path, columns)
                break
            except Exception:  # a malformed file: its reader says so, in one line, when the road is built
                continue
        if distances is None:
            return
        end, driven = float(distances[-1]), driven + csv.start_m
        fix = f"the profile ends at {end:g} m"
    else:
        return  # closed-form roads are defined everywhere
    if driven + reach_m > end * (1 + 1e-12):
        raise _error(config, f"{where} looks past the end of the {road_name} road: the run ends at {driven:g} m and "
                          f"the last scan reaches {driven + reach_m:g} m, beyond the road's {end:g} m ({fix}; "
                          "or shorten the range or the run)")


class RoadPreview:
    """The sensors of every wheel (module text).

    Args:
        samples: W of each wheel's road at t = T i, i = 0 .. steps + N: shape (wheels, steps + N + 1), m.
        n: N, samples ahead of the one under the wheel.
        delay_periods: d.
        noise_std_m: the noise of each sample, m.
        dropout: the probability that a period's scan is lost.
        control_period_s: T, s.
        followers: rear wheel index -> (front wheel index, m): the rear wheels of ``rear: wheelbase`` or ``both``.
        fuse: ``rear: both``: the followers have sensors of their own too, fused with the front's record.
        single: the quarter bus (scans of shape (N + 1,)), else (wheels, N + 1).
    """

    def __init__(self, samples: np.ndarray, n: int, delay_periods: int, noise_std_m: float, dropout: float,
                 control_period_s: float, followers: dict[int, tuple[int, int]] | None = None, single: bool = False,
                 fuse: bool = False):
        self.samples, self.n, self.delay = np.asarray(samples, dtype=float), int(n), int(delay_periods)
        self.noise_std_m, self.dropout, self.period = float(noise_std_m), float(dropout), float(control_period_s)
        self.followers = dict(followers or {})
        self.fuse = bool(fuse)
        self.wheels = self.samples.shape[0]
        self.sensors = [i for i in range(self.wheels) if self.fuse or i not in self.followers]
        self._fronts = sorted({front for front, _ in self.followers.values()})
        self.single = single
        self.reset()

    def reset(self) -> None:
        """No scan delivered yet; each wheel sees the level road (module text)."""
        level = np.zeros(self.n + 1)
        # Each sensor's delivered (scan, step it was taken, measured: not the level road assumed at the start);
        # the history of the scans a front sensor delivered, for its followers.
        self._delivered = {i: (level, -self.delay, False) for i in self.sensors}
        self._history = {i: collections.deque([(level, None)]) for i in self._fronts}  # None: before the start

    def _scan(self, wheel: int, step: int, random) -> np.ndarray:
        scan = self.samples[wheel, step: step + self.n + 1]
        if len(scan) < self.n + 1:  # past the precomputed steps (a longer loop than the task's): hold the last
            scan = np.concatenate([scan, np.full(self.n + 1 - len(scan), self.samples[wheel, -1])])
        if self.noise_std_m > 0:
            scan = scan + self.noise_std_m * random.standard_normal(self.n + 1)
        return scan

    def observe(self, observation, time_s: float, random) -> None:
        """Adds ``road_preview`` and ``road_preview_age_s`` at time ``time_s`` to ``observation`` in place."""
        k = round(time_s / self.period)
        taken = k - self.delay
        for i in self.sensors:
            if taken < 0 or (self.dropout > 0 and random.uniform() < self.dropout and k > 0):
                continue  # nothing due yet, or this period's scan is lost: the last one stays
            if self._delivered[i][1] != taken or not self._delivered[i][2]:  # the level road is no scan of step 0
                self._delivered[i] = (self._scan(i, taken, random), taken, True)
                if i in self._history:
                    self._history[i].append(self._delivered[i][:2])
        scans, ages = np.empty((self.wheels, self.n + 1)), np.empty(self.wheels)
        for i in range(self.wheels):
            if i in self.followers:
                front, lag = self.followers[i]
                history = self._history[front]
                while len(history) > 1 and history[1][1] <= k - lag:
                    history.popleft()  # a newer scan old enough for this wheel supersedes it
                scan, step = history[0]
                parts = [(scan, k - lag - step)] if step is not None and step <= k - lag else []
                if self.fuse and self._delivered[i][2]:
                    parts.append((self._delivered[i][0], k - self._delivered[i][1]))
                if not parts:  # the front has seen nothing of this wheel's road yet: the level road
                    scans[i], ages[i] = 0.0, 0.0
                elif len(parts) == 1:
                    scans[i], ages[i] = parts[0][0], parts[0][1] * self.period
                else:
                    scans[i], ages[i] = self._fused(parts), 0.0
            else:
                scan, step, _ = self._delivered[i]
                scans[i], ages[i] = scan, (k - step) * self.period
        if self.single:
            observation["road_preview"], observation["road_preview_age_s"] = scans[0], np.array(ages[0])
        else:
            observation["road_preview"], observation["road_preview_age_s"] = scans, ages

    def _fused(self, parts) -> np.ndarray:
        """Two scans of one road, each re-registered to now (sample j + age is j periods ahead), averaged where
        both reach; beyond one's end the other's samples; beyond both, the far end of the scan that reaches
        farther (the younger) held, as a single stale scan is (averaging the two held ends, heights of two
        different places, would put a false step there)."""
        index = np.arange(self.n + 1)
        aligned, valid = [], []
        for scan, age in parts:
            aligned.append(scan[np.minimum(index + age, self.n)])
            valid.append(index + age <= self.n)
        (a, b), (va, vb) = aligned, valid
        farther = a if parts[0][1] <= parts[1][1] else b
        return np.where(va & vb, 0.5 * (a + b), np.where(va, a, np.where(vb, b, farther)))


def _steps(config) -> int:
    return round(config.simulation.duration_s / config.simulation.control_period_s)


def _sample_times(config, n: int) -> np.ndarray:
    return np.arange(_steps(config) + n + 1) * config.simulation.control_period_s


def _common(config) -> dict:
    p = config.preview
    return dict(delay_periods=round(p.delay_s / config.simulation.control_period_s), noise_std_m=p.noise_std_m,
                dropout=p.dropout, control_period_s=config.simulation.control_period_s)


def for_quarter_bus(config, road_name: str, road) -> RoadPreview | None:
    """The quarter bus's sensor on ``road`` (task ``road_name``), or None when ``preview`` is off."""
    n = sample_count(config, road_name, "quarter_bus")
    if n == 0:
        return None
    samples = np.asarray(road.height(_sample_times(config, n)), dtype=float).reshape(1, -1)
    return RoadPreview(samples, n, single=True, **_common(config))


def for_bus(config, road_name: str, road, wheelbase_m: float) -> RoadPreview | None:
    """A bus's sensors on ``road`` (a ``sim.roads.tracks.VehicleRoad``), or None when ``preview`` is off."""
    from sim.roads.tracks import TRACK_OF_CORNER

    n = sample_count(config, road_name, "full_bus" if "fr" in road.corners else "half_bus")
    if n == 0:
        return None
    corners = list(road.corners)
    samples = np.asarray(road.height(_sample_times(config, n)), dtype=float).T  # (corners, times)
    followers = {}
    if config.preview.rear in ("wheelbase", "both"):
        lag = round(wheelbase_m / (speed_m_s(config, road_name) * config.simulation.control_period_s))
        for i, corner in enumerate(corners):
            if corner.startswith("r"):
                front = "f" + corner[1]
                assert TRACK_OF_CORNER[front] == TRACK_OF_CORNER[corner]
                followers[i] = (corners.index(front), lag)
    return RoadPreview(samples, n, followers=followers, fuse=config.preview.rear == "both", **_common(config))


def check_run(config, road_name: str, controllers: dict, vehicle: str | None = None) -> list[str]:
    """Checks the sensor against the road before any work (ConfigError, one line) and returns the
    warnings of a run of ``controllers`` (name -> built controller): those that ignore the scans
    when there is a sensor; without one, a preview controller run on its own (not in ``--ctrl all``)."""
    n = sample_count(config, road_name, vehicle)
    warnings = []
    if n:
        ignoring = [name for name, c in controllers.items() if not _uses_preview(c)]
        if ignoring:
            warnings.append(f"preview: {', '.join(ignoring)} {'does' if len(ignoring) == 1 else 'do'} not use the "
                            "road preview; the sensor runs, its scans are not read")
    else:
        wanting = [name for name, c in controllers.items() if _uses_preview(c)]
        if wanting and len(controllers) == 1:
            inner = getattr(controllers[wanting[0]], "controllers", None)
            cls = type(inner[0] if inner else getattr(controllers[wanting[0]], "coupled", None) or controllers[wanting[0]])
            warnings.append(f"preview: {', '.join(wanting)} without a road preview (preview.range_m is 0): "
                            f"{getattr(cls, 'without_preview', 'the feedback part alone, the discrete LQR')}")
    return warnings


def _uses_preview(controller) -> bool:
    inner = getattr(controller, "controllers", None)  # controllers.decoupled.Decoupled
    coupled = getattr(controller, "coupled", None)  # controllers.one_station.OneStation
    return bool(getattr(type(inner[0] if inner else coupled or controller), "uses_preview", False))
