"""The quarter bus as a dm_control Physics, with accessors named for physical quantities."""

from __future__ import annotations

import warnings

import mujoco

# dm_control picks its OpenGL backend when dm_control.mujoco is first imported: with MUJOCO_GL
# unset it tries GLFW first, and glfw.init() without a display reports GLFWError as a Python
# warning ("X11: The DISPLAY environment variable is missing"), printed on import. The suite
# never renders through dm_control (render/ has its own offscreen context), so those warnings
# are dropped here, and only here: MUJOCO_GL itself is the entry points' to set.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", module="glfw")
    from dm_control import mujoco as dm_mujoco
    from dm_control.mujoco import wrapper as dm_wrapper

from models import quarter_bus as qb


def drive_road_plates(road, t, h, qpos, qvel, ctrl, road_dof, wheel_dof, road_actuator,
                      tyre_spring_length, tyre_stiffness, tyre_damping, road_mass) -> None:
    """Sets road plates on the profile at time ``t`` and their drives for the step of ``h`` s.

    Position and velocity become W(t) and W'(t); the drive gives the constant
    acceleration that reaches W(t + h) at the step's end, plus what cancels the
    tyre's reaction: the tyre tendon L = Y2 - W carries f = -k2 (L - L0) - c2 L',
    which acts on the plate as -f (its coefficient). The addresses and tyre
    constants are one plate's (ints, floats) or many plates' (index arrays or
    slices, arrays): the single bus, the lean loop and the batch all call this,
    so that they do the same floating-point operations.
    """
    height, rate = road.at(t)
    qpos[road_dof] = height
    qvel[road_dof] = rate
    acceleration = 2.0 * (road.at(t + h)[0] - height - rate * h) / (h * h)
    stretch = (qpos[wheel_dof] - height) - tyre_spring_length
    tyre_force = -tyre_stiffness * stretch - tyre_damping * (qvel[wheel_dof] - rate)
    ctrl[road_actuator] = acceleration + tyre_force / road_mass


class Physics(dm_mujoco.Physics):
    """Physics of the quarter bus; every quantity is a deviation from the rest state, SI units.

    The road plate follows a ``Road`` given with ``set_road``: at the start of
    every physics step its position and velocity are set to W(t) and W'(t), and
    its drive gives it the constant acceleration that brings it to W(t + h) at
    the step's end, whatever the tyre force. The road then follows the profile
    to third order within each step, which the RK4 integrator needs to keep its
    accuracy (a road held still within the step leaves errors near 1e-2).
    """

    _road = None

    @classmethod
    def from_mujoco_model(cls, model: mujoco.MjModel) -> "Physics":
        """Wraps a compiled ``mujoco.MjModel`` (``from_model`` wants dm_control's wrapper)."""
        return cls(dm_wrapper.MjData(dm_wrapper.MjModel(model)))

    def set_road(self, road) -> None:
        self._road = road

    @property
    def road(self):
        return self._road

    # -- state --------------------------------------------------------------------------
    # Accessors read cached addresses: named indexing costs microseconds a call,
    # as much as a whole physics step of this model.
    def body_displacement(self) -> float:
        """Y1, m."""
        return float(self.data.qpos[self._body_dof])

    def body_velocity(self) -> float:
        """Y1', m/s."""
        return float(self.data.qvel[self._body_dof])

    def wheel_displacement(self) -> float:
        """Y2, m."""
        return float(self.data.qpos[self._wheel_dof])

    def wheel_velocity(self) -> float:
        """Y2', m/s."""
        return float(self.data.qvel[self._wheel_dof])

    def road_height(self) -> float:
        """W, m."""
        return float(self.data.qpos[self._road_dof])

    def road_rate(self) -> float:
        """W', m/s."""
        return float(self.data.qvel[self._road_dof])

    # -- sensors ------------------------------------------------------------------------
    def _sensor(self, name: str, axis: int = 0) -> float:
        return float(self.data.sensordata[self._sensor_adr[name] + axis])

    def suspension_deflection(self) -> float:
        """Y1 - Y2, m (the paper's output)."""
        return self._sensor("suspension_deflection")

    def suspension_velocity(self) -> float:
        """Y1' - Y2', m/s."""
        return self._sensor("suspension_velocity")

    def tyre_deflection(self) -> float:
        """Y2 - W, m (positive when the tyre is less compressed than at rest)."""
        return self._sensor("tyre_deflection")

    def body_acceleration(self) -> float:
        """Y1'', m/s^2: the body accelerometer with gravity taken out."""
        return self._sensor("body_accelerometer", 2) - self._gravity

    def wheel_acceleration(self) -> float:
        """Y2'', m/s^2: the wheel accelerometer with gravity taken out."""
        return self._sensor("wheel_accelerometer", 2) - self._gravity

    def active_force(self) -> float:
        """F, N: the force the actuator applies now."""
        return float(self.data.ctrl[self._force_actuator])

    def trace_row(self, force_n: float) -> tuple:
        """One row of ``sim.suite.trace.COLUMNS`` with the force ``force_n`` applied."""
        return (self.data.time, self.road_height(), self.road_rate(), self.body_displacement(),
                self.body_velocity(), self.wheel_displacement(), self.wheel_velocity(), force_n,
                self.body_acceleration())

    # -- actuation ----------------------------------------------------------------------
    def set_active_force(self, force_n: float) -> None:
        self.data.ctrl[self._force_actuator] = force_n

    def drive_road(self) -> None:
        """Puts the road plate on the profile at the current time (see the class text)."""
        if self._road is None:
            return
        model, data, tyre = self.model, self.data, self._tyre_tendon
        drive_road_plates(self._road, data.time, model.opt.timestep, data.qpos, data.qvel, data.ctrl,
                          self._road_dof, self._wheel_dof, self._road_actuator,
                          model.tendon_lengthspring[tyre, 0], model.tendon_stiffness[tyre],
                          model.tendon_damping[tyre], self._road_mass)

    def _cache_ids(self) -> None:
        model = self.model
        self._road_dof = int(model.jnt_dofadr[model.joint(qb.ROAD_JOINT).id])
        self._wheel_dof = int(model.jnt_dofadr[model.joint(qb.WHEEL_JOINT).id])
        self._body_dof = int(model.jnt_dofadr[model.joint(qb.BODY_JOINT).id])
        for joint in (qb.ROAD_JOINT, qb.WHEEL_JOINT, qb.BODY_JOINT):  # qpos and qvel share indices
            if model.jnt_qposadr[model.joint(joint).id] != model.jnt_dofadr[model.joint(joint).id]:
                raise ValueError(f"joint {joint} must have equal qpos and qvel addresses")
        self._sensor_adr = {model.sensor(i).name: int(model.sensor_adr[i]) for i in range(model.nsensor)}
        self._force_actuator = model.actuator(qb.ACTIVE_FORCE).id
        self._gravity = -float(model.opt.gravity[2])
        self._tyre_tendon = model.tendon(qb.TYRE_TENDON).id
        road_actuator = model.actuator(qb.ROAD_DRIVE)
        self._road_actuator = road_actuator.id
        self._road_mass = float(road_actuator.gear[0])
        body_mass = float(model.body("road_plate").mass[0])
        if abs(body_mass - self._road_mass) > 1e-9 * body_mass:
            raise ValueError(f"road_drive gear {self._road_mass} must equal the road plate mass {body_mass}")

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self._cache_ids()

    # -- stepping -----------------------------------------------------------------------
    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps with the road on its profile, then syncs every
        derived quantity (sensors included) with the new state."""
        with self.check_invalid_state():
            for _ in range(nstep):
                self.drive_road()
                mujoco.mj_step(self.model.ptr, self.data.ptr)
            self.drive_road()
            mujoco.mj_forward(self.model.ptr, self.data.ptr)
