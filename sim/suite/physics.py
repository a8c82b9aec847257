"""Any vehicle as a dm_control Physics, with accessors named for physical quantities.

Every quantity is a deviation from the rest state, SI units, angles in rad. The
accessors are by station (``road_height``, ``body_displacement``, ... : the station's
value) and by body dof (``heave``, ``pitch``, ``roll`` and their rates and
accelerations). A station's value is squeezed as ``models.vehicle`` names are: a float
on a one-station vehicle (the quarter bus), an array in station order otherwise. The
addresses are the model's own (``sim.suite.layout.StationLayout``).
"""

from __future__ import annotations

import collections
import warnings

import mujoco
import numpy as np

# dm_control picks its OpenGL backend when dm_control.mujoco is first imported: with MUJOCO_GL
# unset it tries GLFW first, and glfw.init() without a display reports GLFWError as a Python
# warning ("X11: The DISPLAY environment variable is missing"), printed on import. The suite
# never renders through dm_control (render/ has its own offscreen context), so those warnings
# are dropped here, and only here: MUJOCO_GL itself is the entry points' to set.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", module="glfw")
    from dm_control import mujoco as dm_mujoco
    from dm_control.mujoco import wrapper as dm_wrapper

from sim.suite.layout import StationLayout, drive_road_plates  # noqa: F401 - its callers' door


class Physics(dm_mujoco.Physics):
    """Physics of a vehicle (see the module text).

    The road plates follow the road given with ``set_road`` (a ``Road`` under the one station
    of a body in heave alone, else a ``sim.roads.tracks.VehicleRoad``): at the start of every
    physics step each plate's position and velocity are set to W(t) and W'(t), and its drive
    gives it the constant acceleration that brings it to W(t + h) at the step's end, whatever
    the tyre force. The road then follows the profile to third order within each step, which
    the RK4 integrator needs to keep its accuracy (a road held still within the step leaves
    errors near 1e-2).
    """

    _road = None

    @classmethod
    def from_mujoco_model(cls, model: mujoco.MjModel) -> "Physics":
        """Wraps a compiled ``mujoco.MjModel`` (``from_model`` wants dm_control's wrapper)."""
        return cls(dm_wrapper.MjData(dm_wrapper.MjModel(model)))

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self.layout = StationLayout(self.model.ptr)
        self._views = StationLayout.memoryviews(data)

    def set_road(self, road) -> None:
        if road is not None and not self.layout.direct and tuple(road.corners) != self.layout.stations:
            raise ValueError(f"road for corners {road.corners}, the {self.vehicle} has {self.layout.stations}")
        self._road = road

    @property
    def road(self):
        return self._road

    @property
    def vehicle(self) -> str:
        return self.layout.vehicle

    @property
    def stations(self) -> tuple[str, ...]:
        return self.layout.stations

    corners = stations  # the bus's name

    def corner_positions_m(self) -> dict[str, tuple[float, float]]:
        """{s: (x_s, y_s)} from the centre of mass, m, as the model's tendons hold them."""
        layout = self.layout
        return {c: (float(x), float(y)) for c, x, y in zip(layout.stations, layout.x_m, layout.y_m)}

    # -- body (by dof) --------------------------------------------------------------------
    def _body(self, array, dof, name: str) -> float:
        if dof is None:
            raise ValueError(f"the {self.vehicle.replace('_', ' ')} has no {name}")
        return float(array[dof])

    def heave(self) -> float:
        """Z, m."""
        return self._body(self.data.qpos, self.layout.heave_dof, "heave")

    def heave_velocity(self) -> float:
        """Z', m/s."""
        return self._body(self.data.qvel, self.layout.heave_dof, "heave")

    def heave_acceleration(self) -> float:
        """Z'', m/s^2."""
        return self._body(self.data.qacc, self.layout.heave_dof, "heave")

    def pitch(self) -> float:
        """theta, rad (positive nose down)."""
        return self._body(self.data.qpos, self.layout.pitch_dof, "pitch")

    def pitch_rate(self) -> float:
        """theta', rad/s."""
        return self._body(self.data.qvel, self.layout.pitch_dof, "pitch")

    def pitch_acceleration(self) -> float:
        """theta'', rad/s^2."""
        return self._body(self.data.qacc, self.layout.pitch_dof, "pitch")

    def roll(self) -> float:
        """phi, rad (positive left side up)."""
        return self._body(self.data.qpos, self.layout.roll_dof, "roll")

    def roll_rate(self) -> float:
        """phi', rad/s."""
        return self._body(self.data.qvel, self.layout.roll_dof, "roll")

    def roll_acceleration(self) -> float:
        """phi'', rad/s^2."""
        return self._body(self.data.qacc, self.layout.roll_dof, "roll")

    # -- stations (a float for one station, else an array in station order) ---------------
    # Accessors read cached addresses: named indexing costs microseconds a call, as much as a
    # whole physics step of the quarter bus.
    def _station(self, values: np.ndarray):
        return float(values[0]) if self.layout.direct else values.copy()

    def body_displacement(self):
        """Y1, m: the body point above each station, Z - x theta + y phi."""
        return self._station(self.layout.body_points(self.data.qpos))

    def body_velocity(self):
        """Y1', m/s."""
        return self._station(self.layout.body_points(self.data.qvel))

    def body_acceleration(self):
        """Y1'', m/s^2 (a body in heave alone: its accelerometer with gravity taken out)."""
        layout = self.layout
        if layout.direct:
            return float(self.data.sensordata[layout._sensors[2]]) - layout.gravity  # noqa: SLF001
        return layout.body_points(self.data.qacc)

    def wheel_displacement(self):
        """Y2, m."""
        return self._station(self.data.qpos[self.layout.wheel_dof])

    def wheel_velocity(self):
        """Y2', m/s."""
        return self._station(self.data.qvel[self.layout.wheel_dof])

    def wheel_acceleration(self):
        """Y2'', m/s^2: each wheel's accelerometer with gravity taken out."""
        values = self.data.sensordata[self.layout.wheel_acc_adr]
        return float(values[0]) - self.layout.gravity if self.layout.direct else values - self.layout.gravity

    def road_height(self):
        """W, m."""
        return self._station(self.data.qpos[self.layout.road_dof])

    def road_rate(self):
        """W', m/s."""
        return self._station(self.data.qvel[self.layout.road_dof])

    def suspension_deflection(self):
        """Y1 - Y2, m (the sensor across each suspension; the paper's output)."""
        return self._station(self.data.sensordata[self.layout.deflection_adr])

    def suspension_velocity(self):
        """Y1' - Y2', m/s."""
        return self._station(self.data.sensordata[self.layout.deflection_rate_adr])

    def tyre_deflection(self):
        """Y2 - W, m (positive when the tyre is less compressed than at rest)."""
        return self._station(self.data.sensordata[self.layout.tyre_deflection_adr])

    def active_force(self):
        """F, N: the forces the actuators apply now."""
        return self._station(self.data.ctrl[self.layout.force_actuator])

    def set_active_force(self, forces_n) -> None:
        self.data.ctrl[self.layout.force_actuator] = forces_n

    # -- the task's reads -----------------------------------------------------------------
    def observations(self) -> collections.OrderedDict:
        """Every station's OBSERVATIONS, then the body's (``StationLayout.observations``)."""
        data = self.data
        return self.layout.observations(data.qpos, data.qvel, data.qacc, data.sensordata)

    def trace_row(self, forces_n):
        """One row of ``sim.suite.trace.columns(vehicle)`` with ``forces_n`` applied."""
        data = self.data
        return self.layout.trace_row(data.time, data.qpos, data.qvel, data.qacc, forces_n, data.sensordata)

    # -- stepping -------------------------------------------------------------------------
    def drive_road(self) -> None:
        """Puts every road plate on its profile at the current time (see the class text)."""
        if self._road is None:
            return
        self.layout.drive_road(self._road, self.data.time, self.model.opt.timestep, *self._views)

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps with the roads on their profiles, then syncs every
        derived quantity (sensors and accelerations included) with the new state."""
        with self.check_invalid_state():
            for _ in range(nstep):
                self.drive_road()
                mujoco.mj_step(self.model.ptr, self.data.ptr)
            self.drive_road()
            mujoco.mj_forward(self.model.ptr, self.data.ptr)

