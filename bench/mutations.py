"""Deliberate single mutations of the library, each run against the tests that cover it.

A mutation is one small bug made on purpose (a sign, a factor, a term left out, a copy of a law
changed); it is caught when one of its covering tests fails. Prints one line per mutation and
the caught fraction. Not part of the test suite: it runs pytest many times (minutes).

Each round works in a throw-away copy of the tree (the files git tracks or would track), never
in the tree itself, so an interrupted round leaves nothing mutated. ``--tests-from REV`` takes
``tests/`` from another revision, to measure what the suite of that revision catches (the
"before" figure of issue 20: ``--tests-from 3318bd6``).

    python bench/mutations.py                     # every mutation, the tests of the working tree
    python bench/mutations.py --only pid nn_eta   # the mutations whose id starts with one of these
    python bench/mutations.py --tests-from 3318bd6
    python bench/mutations.py --list
    python bench/mutations.py --check             # every mutation still finds its text (no tests run)

Measured on 2026-12-23 (2 shared cores; about 20 minutes a round):

    python bench/mutations.py --tests-from 3318bd6   # the suite before issue 20's tests (run in parts)
        caught 39 of 51 (76 %); escaped: iso_waviness, pid_antiwindup, nn_eta_zero_shared,
        frequency_csv_swap, env_plant_damping, reward_band, tyre_force_damping_sign, vdv_root,
        fourth_powers, env_reward_travel, sweep_normal_std, env_divergence_sign
    python bench/mutations.py                        # with them
        caught 51 of 51 (100 %)
    python bench/mutations.py --only run_id numba_stamp   # the run id and the compiled cache (lead)
        caught 3 of 3 (100 %); the first escaped 3318bd6's suite (issue 20), which had the second
        and third bugs in its code (tests/test_run_id.py and tests/test_numba_cache.py fail there)
    python bench/mutations.py --only iso_waviness frequency_csv_swap tyre_damping_c1 gravity_fixed \
        road_plate_drive body_acc_gravity trace_road_rate sweep_relative sweep_normal_std
        (2026-12-25: the nine whose code had moved during issue 21, pointed at where it is now)
        caught 9 of 9; trace_road_rate only once tests/test_fast_episode.py was among its tests (the mutated
        row is the lean loop's; the dm_control loop's trace_row, which tests/test_appendix_a.py reads, is another)

numba's on-disk cache does not see a change in a function that a compiled loop inlines from
another file; a mutation of a file that holds compiled code (or that compiled code imports from)
therefore runs with a fresh, empty cache folder (it compiles again: slower).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
_TIMEOUT_S = 600


@dataclasses.dataclass(frozen=True)
class Mutation:
    id: str
    area: str
    what: str
    edits: tuple  # (path, old text, new text): every occurrence of old is replaced (at least one)
    tests: tuple  # pytest arguments: test files, or file::test, or -k expressions
    fresh_numba: bool = False  # compiled code inlines what this changes from another file


def M(id, area, what, edits, tests, fresh_numba=False):  # noqa: N802 - the table's constructor
    return Mutation(id, area, what, tuple(edits), tuple(tests), fresh_numba)


MUTATIONS = [
    # -- the five of issue 20's review -------------------------------------------------------------
    M("iso_waviness", "roads", "the quarter-bus iso task ignores roads.iso.waviness (always 2)",
      [("sim/suite/roads.py", "length_m, road.waviness,", "length_m, 2.0,")],
      ["tests/test_iso_roads.py"]),
    M("pid_antiwindup", "controllers", "anti-windup removed from every copy of the PID law (integral clamp kept)",
      [("controllers/pid.py", "integral = np.where(winding_up, self._integral, integral)", "pass"),
       ("controllers/pid.py", "            integral = held  # winding up: hold it\n", "            pass\n"),
       ("sim/batch/warp_kernels.py", "            integral = held\n", "            pass\n")],
      ["tests/test_controllers.py", "tests/test_compiled_loop.py", "tests/test_warp_backend.py", "-k", "pid or windup"],
      fresh_numba=True),
    M("nn_eta_zero", "controllers", "the network's learning rate is 0 for the default (normalised) update",
      [("controllers/rtrl_compiled.py", "        scale /= NORMALISE_EPS + total\n",
        "        scale = 0.0 * total\n")],
      ["tests/test_nn_controller.py", "tests/test_nn_network.py"], fresh_numba=True),
    M("nn_eta_zero_shared", "controllers", "the learning rate given to both kernels is 0 for the normalised update",
      [("controllers/nn.py", "self._learn_args = (params.learning_rate, params.momentum,",
        "self._learn_args = (params.learning_rate * (params.update == \"plain\"), params.momentum,")],
      ["tests/test_nn_controller.py", "tests/test_nn_network.py"]),
    M("frequency_csv_swap", "analysis", "sim.frequency's CSV: the W and W' magnitude columns swapped",
      [("sim/analysis/frequency_files.py", "row += [f\"{abs(value):.8g}\", f\"{math.degrees(np.angle(value)):.4f}\",\n"
                            "                            f\"{abs(kinds['velocity'][output][i]):.8g}\"]",
        "row += [f\"{abs(kinds['velocity'][output][i]):.8g}\", f\"{math.degrees(np.angle(value)):.4f}\",\n"
        "                            f\"{abs(value):.8g}\"]")],
      ["tests/test_frequency.py", "-k", "csv"]),
    # -- physics ---------------------------------------------------------------------------------
    M("tyre_preload", "physics", "the tyre preload carries m1 only, not m1 + m2",
      [("models/quarter_bus.py", "tyre = (plant.m1 + plant.m2) * gravity_m_s2 / plant.k2",
        "tyre = plant.m1 * gravity_m_s2 / plant.k2")],
      ["tests/test_model.py"]),
    M("tyre_damping_c1", "physics", "the tyre tendon gets c1 instead of c2",
      [("models/builder.py", "(qb.TYRE_TENDON, station.k2, station.c2, preloads[1])",
        "(qb.TYRE_TENDON, station.k2, station.c1, preloads[1])")],
      ["tests/test_model.py", "tests/test_appendix_a.py::test_trace_rows_satisfy_appendix_a"]),
    M("gravity_fixed", "physics", "the model's gravity is 9.8 whatever gravity_m_s2 (the preloads use it)",
      [("models/builder.py", "spec.option.gravity = [0.0, 0.0, -gravity_m_s2]",
        "spec.option.gravity = [0.0, 0.0, -9.8]")],
      ["tests/test_model.py"]),
    M("road_plate_drive", "physics", "the road plate's drive reaches half of W(t + h) (factor 1 for 2)",
      [("sim/suite/layout.py", "acceleration = 2.0 * (road.at(t + h)[0] - height - rate * h) / (h * h)",
        "acceleration = 1.0 * (road.at(t + h)[0] - height - rate * h) / (h * h)")],
      ["tests/test_model.py", "tests/test_appendix_a.py"]),
    M("body_acc_gravity", "physics", "the body accelerometer keeps gravity (a constant offset of g)",
      [("sim/suite/physics.py", "return float(self.data.sensordata[layout._sensors[2]]) - layout.gravity",
        "return float(self.data.sensordata[layout._sensors[2]])")],
      ["tests/test_model.py", "tests/test_tasks.py", "-k", "not every_controller"]),
    M("wheel_mass_batch", "batch", "the batched copies' wheel mass is m1 (models.quarter_bus.write_plant)",
      [("models/quarter_bus.py", 'model.body(prefix + "wheel").mass[0] = plant.m2',
        'model.body(prefix + "wheel").mass[0] = plant.m1')],
      ["tests/test_batch_physics.py", "-k", "plants_written or each_copy"]),
    M("env_plant_damping", "envs", "the env's plant writer (models.quarter_bus.write_plant) puts c1 on the tyre",
      [("models/quarter_bus.py", "(TYRE_TENDON, plant.k2, plant.c2, tyre_preload)",
        "(TYRE_TENDON, plant.k2, plant.c1, tyre_preload)")],
      ["tests/test_envs.py", "-k", "not check_env"]),
    M("reward_band", "physics", "the dm_control task's settling band is 20 % instead of 2 %",
      [("sim/suite/tasks.py", "_SETTLING_BAND = 0.02", "_SETTLING_BAND = 0.2")],
      ["tests/test_tasks.py", "-k", "not every_controller"]),
    M("realism_lag", "physics", "the actuator lag moves the whole way each period (no lag)",
      [("sim/suite/realism.py", "force = previous + self.lag_gain * (command_n - previous)", "force = command_n")],
      ["tests/test_realism.py"]),
    # -- roads -----------------------------------------------------------------------------------
    M("iso_class_factor", "roads", "ISO classes two times apart instead of four",
      [("sim/roads/iso8608.py", "CLASS_A_GD_M3 * 4.0 ** ROAD_CLASSES.index", "CLASS_A_GD_M3 * 2.0 ** ROAD_CLASSES.index")],
      ["tests/test_iso_roads.py"]),
    M("iso_amplitude", "roads", "the ISO line amplitude loses its factor 2: sqrt(Gd dn) for sqrt(2 Gd dn)",
      [("sim/roads/iso8608.py", "amplitude = np.sqrt(2.0 * psd(n) / length_m)", "amplitude = np.sqrt(psd(n) / length_m)")],
      ["tests/test_iso_roads.py"]),
    M("step_rate_scalar", "roads", "the step's scalar rate (StepRoad.at) is twice the derivative",
      [("sim/roads/base.py", "0.5 * math.pi * self.step_height_m * math.sin(math.pi * s) / self.rise_time_s)",
        "math.pi * self.step_height_m * math.sin(math.pi * s) / self.rise_time_s)")],
      ["tests/test_roads.py", "tests/test_model.py"]),
    M("bump_rate", "roads", "the bump's rate (BumpRoad.rate and .at) has the wrong sign",
      [("sim/roads/base.py", "rate[inside] = math.pi * self.bump_height_m * np.sin(2 * math.pi * within) / self.duration_s",
        "rate[inside] = -math.pi * self.bump_height_m * np.sin(2 * math.pi * within) / self.duration_s"),
       ("sim/roads/base.py", "                math.pi * self.bump_height_m * math.sin(2 * math.pi * s) / self.duration_s)",
        "                -math.pi * self.bump_height_m * math.sin(2 * math.pi * s) / self.duration_s)")],
      ["tests/test_roads.py", "tests/test_model.py"]),
    M("sine_rate", "roads", "the sine road's rate forgets omega (A cos for A omega cos), every path",
      [("sim/roads/profiles.py", "(self.amplitude_m * omega * np.cos(omega * t))[()]",
        "(self.amplitude_m * np.cos(omega * t))[()]"),
       ("sim/roads/profiles.py", "return self.amplitude_m * math.sin(omega * t), self.amplitude_m * omega * math.cos(omega * t)",
        "return self.amplitude_m * math.sin(omega * t), self.amplitude_m * math.cos(omega * t)")],
      ["tests/test_iso_roads.py", "tests/test_roads.py"]),
    M("coherence_identical", "roads", "two-track coherence: the independent model gives identical tracks",
      [("sim/roads/two_track.py", "        return np.zeros_like(n)\n", "        return np.ones_like(n)\n")],
      ["tests/test_two_track.py"]),
    # -- controllers -----------------------------------------------------------------------------
    M("pid_derivative_sign", "controllers", "the PID's derivative term has the wrong sign in every copy",
      [("controllers/pid.py", "error_rate = -rate\n", "error_rate = rate\n"),
       ("controllers/pid.py", "derivative = kd * -measured_rate", "derivative = kd * measured_rate"),
       ("controllers/pid.py", "[self.kd * -measured_rate for", "[self.kd * measured_rate for"),
       ("sim/batch/warp_kernels.py", "derivative = kd * (-measured_rate)", "derivative = kd * measured_rate")],
      ["tests/test_controllers.py"], fresh_numba=True),
    M("groundhook_sign", "controllers", "groundhook pushes the wrong way in both copies (-c_ground Y2')",
      [("controllers/skyhook.py", "+ c_ground * np.asarray(observation[\"wheel_velocity\"]",
        "- c_ground * np.asarray(observation[\"wheel_velocity\"]"),
       ("sim/batch/compiled_laws.py", "f = -gains[0] * observed[3, i] + gains[1] * observed[5, i]",
        "f = -gains[0] * observed[3, i] - gains[1] * observed[5, i]")],
      ["tests/test_controllers.py", "tests/test_baselines.py", "tests/test_compiled_loop.py", "-k",
       "not lqr and not estimate and (hook or hybrid or force or batch or law)"], fresh_numba=True),
    M("clip_none", "controllers", "Controller.clip does not clip one bus's force",
      [("controllers/base.py", "return float(min(max(force, -limit), limit))", "return float(force)")],
      ["tests/test_controllers.py", "tests/test_baselines.py"]),
    M("sa_sky_sign", "controllers", "the semi-active skyhook switches on Y1' v < 0 instead of > 0",
      [("controllers/semi_active.py", "return np.where(y1 * v > 0, -c_sky * y1, 0.0)",
        "return np.where(y1 * v < 0, -c_sky * y1, 0.0)")],
      ["tests/test_semi_active.py", "-k", "hand or nearest or energy"]),
    M("lqr_travel_weight", "controllers", "the LQR's travel weight is 1 / s_ref, not 1 / s_ref^2",
      [("controllers/lqr.py", "1.0 / p.travel_ref_m**2", "1.0 / p.travel_ref_m")],
      ["tests/test_baselines.py"]),
    M("lqr_estimator", "controllers", "the LQR's tyre-deflection estimate has the wrong sign",
      [("controllers/lqr.py", "return -tyre_force / k2", "return tyre_force / k2"),
       ("controllers/lqr.py", "- (1.0 - decay) * mean_force / k2", "+ (1.0 - decay) * mean_force / k2")],
      ["tests/test_baselines.py"]),
    M("nn_momentum", "controllers", "the compiled network update drops the momentum term",
      [("controllers/rtrl_compiled.py", "step = q[p] * scale + momentum * velocity[p]", "step = q[p] * scale")],
      ["tests/test_nn_network.py", "tests/test_nn_controller.py"], fresh_numba=True),
    M("nn_leakage", "controllers", "the compiled network update forgets the leakage",
      [("controllers/rtrl_compiled.py", "keep = 1.0 - leakage", "keep = 1.0")],
      ["tests/test_nn_network.py", "tests/test_nn_controller.py"], fresh_numba=True),
    M("nn_tanh_slope", "controllers", "the compiled RTRL slope of a tanh neuron is 1 - h (not 1 - h^2)",
      [("controllers/rtrl_compiled.py", "slope = 1.0 - value * value", "slope = 1.0 - value")],
      ["tests/test_nn_network.py"], fresh_numba=True),
    # -- metrics ---------------------------------------------------------------------------------
    M("settling_band", "metrics", "the settling band is 5 % (single and batched metrics)",
      [("sim/analysis/metrics.py", "SETTLING_BAND = 0.02", "SETTLING_BAND = 0.05")],
      ["tests/test_metrics.py", "tests/test_batch_metrics.py"]),
    M("energy_next_force", "metrics", "actuator energy takes F_(k+1) with the interval k (single metrics)",
      [("sim/analysis/metrics.py", "work = np.abs(trace.F[:-1] * np.diff(deflection))",
        "work = np.abs(trace.F[1:] * np.diff(deflection))")],
      ["tests/test_metrics.py"]),
    M("tyre_force_damping_sign", "metrics", "the dynamic tyre force's damping term has the wrong sign, both copies",
      [("sim/analysis/metrics.py", "tyre_force = k2 * (trace.W - trace.Y2) + c2 * (trace.W_dot - trace.Y2_dot)",
        "tyre_force = k2 * (trace.W - trace.Y2) - c2 * (trace.W_dot - trace.Y2_dot)"),
       ("sim/batch/metrics.py", "tyre_force = k2 * (W - Y2) + c2 * (W_dot - Y2_dot)",
        "tyre_force = k2 * (W - Y2) - c2 * (W_dot - Y2_dot)")],
      ["tests/test_metrics.py", "tests/test_batch_metrics.py"]),
    M("vdv_root", "metrics", "VDV takes a square root instead of a fourth root, both copies",
      [("sim/analysis/comfort.py", "vdv = float(np.sum(fourth_powers(a_w)) * dt) ** 0.25",
        "vdv = float(np.sum(fourth_powers(a_w)) * dt) ** 0.5"),
       ("sim/batch/metrics.py", 'values["vdv_m_s1_75"] = None if vdv_sums is None else float(vdv_sums[i] * dt) ** 0.25',
        'values["vdv_m_s1_75"] = None if vdv_sums is None else float(vdv_sums[i] * dt) ** 0.5')],
      ["tests/test_comfort.py", "tests/test_metrics.py", "tests/test_batch_metrics.py"]),
    M("wk_f5", "metrics", "Wk's upward step at 2.73 Hz instead of 2.37 Hz",
      [("sim/analysis/comfort.py", "f5=2.37, q5=0.91, f6=3.35", "f5=2.73, q5=0.91, f6=3.35")],
      ["tests/test_comfort.py", "tests/test_ride_comfort.py", "-k", "not sim_run and not outside"]),
    M("fourth_powers", "metrics", "fourth_powers squares once (a^2 for a^4)",
      [("sim/analysis/comfort.py", "return np.square(np.square(a_w))", "return np.square(a_w)")],
      ["tests/test_comfort.py", "tests/test_metrics.py", "tests/test_batch_metrics.py"]),
    M("load_ratio_static", "metrics", "the RMS tyre load ratio is divided by m1 g instead of (m1 + m2) g",
      [("sim/analysis/metrics.py", "return (plant.m1 + plant.m2) * STANDARD_GRAVITY_M_S2",
        "return plant.m1 * STANDARD_GRAVITY_M_S2")],
      ["tests/test_metrics.py", "tests/test_comfort.py"]),
    M("airborne_count", "metrics", "a flight that starts at the first row is not counted",
      [("sim/analysis/nonlinear.py", "+ int(bool(flying[:1].any()))", "+ 0")],
      ["tests/test_nonlinear.py", "tests/test_batch_metrics.py", "-k", "airborne or flight or lift or copy"]),
    # -- batch -----------------------------------------------------------------------------------
    M("batch_settling_index", "batch", "the batched settling time is one row early",
      [("sim/batch/metrics.py", "steps - 1 - np.argmax(outside[:, ::-1], axis=1)",
        "steps - 2 - np.argmax(outside[:, ::-1], axis=1)")],
      ["tests/test_batch_metrics.py"]),
    M("batch_energy", "batch", "the batched actuator energy takes F_(k+1) with the interval k",
      [("sim/batch/metrics.py", "work = np.abs(F[:, :-1] * np.diff(deflection, axis=1))",
        "work = np.abs(F[:, 1:] * np.diff(deflection, axis=1))")],
      ["tests/test_batch_metrics.py"]),
    M("batch_road_table", "batch", "the compiled loop's road drive: the plate's acceleration factor 1 for 2",
      [("sim/batch/compiled_loop.py", "ctrl[actuator[f]] = 2.0 * (w_next - w - w_dot * h) / hh",
        "ctrl[actuator[f]] = 1.0 * (w_next - w - w_dot * h) / hh")],
      ["tests/test_compiled_loop.py"], fresh_numba=True),
    # -- envs ------------------------------------------------------------------------------------
    M("env_reward_travel", "envs", "the env's travel term uses the tyre deflection",
      [("sim/envs/setup.py", '"travel": -r.travel * (deflection / r.travel_ref_m) ** 2',
        '"travel": -r.travel * (tyre_deflection / r.travel_ref_m) ** 2')],
      ["tests/test_envs.py", "-k", "not check_env"]),
    M("env_truncation", "envs", "the single env truncates one step late",
      [("sim/envs/quarter.py", "truncated = not diverged and self._steps >= self.setup.steps",
        "truncated = not diverged and self._steps > self.setup.steps")],
      ["tests/test_envs.py", "-k", "not check_env"]),
    M("env_force_scale", "envs", "the vector env applies half the force the action asks (0.5 force_scale_n)",
      [("sim/envs/copies.py", "            force = fractions * setup.force_scale_n",
        "            force = fractions * (0.5 * setup.force_scale_n)")],
      ["tests/test_envs.py", "-k", "not check_env"]),
    # -- a second round, aimed at what every copy shares ----------------------------------------
    M("trace_road_rate", "physics", "the lean loop's trace records the wheel's velocity as W'",
      [("sim/suite/layout.py", "road_dof, nq + road_dof, self.heave_dof", "road_dof, nq + wheel_dof, self.heave_dof")],
      ["tests/test_appendix_a.py", "tests/test_fast_episode.py", "-k", "recorded or rows or bit_identical"]),
    M("realism_noise_std", "physics", "each sensor's noise has half its configured standard deviation",
      [("sim/suite/realism.py", "observation[name] + std * random.standard_normal()",
        "observation[name] + 0.5 * std * random.standard_normal()")],
      ["tests/test_realism.py"]),
    M("semi_active_rest", "physics", "a semi-active damper at rest (s' = 0) is commanded to c_max, not c_min",
      [("models/quarter_bus.py", "np.where(moving, wanted, self.c_min_n_s_m)", "np.where(moving, wanted, self.c_max_n_s_m)")],
      ["tests/test_semi_active.py", "-k", "nearest or hand"]),
    M("bus_roll_point", "physics", "the bus's body point above a corner takes - y_c phi for + y_c phi",
      [("sim/suite/layout.py", "points = points + self.y_m * values[self.roll_dof]",
        "points = points - self.y_m * values[self.roll_dof]")],
      ["tests/test_bus_model.py", "tests/test_bus_suite.py", "-k", "accessors or body_point or tendon"]),
    M("wk_highpass_q", "metrics", "Wk's band-limiting high-pass has 2 w1 for sqrt(2) w1 (a Q of 1/2)",
      [("sim/analysis/comfort.py", "[1.0, math.sqrt(2) * w1, w1 * w1]", "[1.0, 2.0 * w1, w1 * w1]")],
      ["tests/test_comfort.py", "tests/test_ride_comfort.py", "-k", "not sim_run and not outside"]),
    M("sweep_relative", "batch", "a relative sweep value is a factor x, not (1 + x)",
      [("sim/batch/sweep_keys.py", "to_value = (lambda x: nominal * (1.0 + x)) if relative",
        "to_value = (lambda x: nominal * x) if relative")],
      ["tests/test_batch_sweep.py", "-k", "not scheduler"]),
    M("sweep_normal_std", "batch", "a sweep's normal draws have twice the configured standard deviation",
      [("sim/batch/sweep_keys.py", "rng.normal(a, b, count)", "rng.normal(a, 2.0 * b, count)")],
      ["tests/test_batch_sweep.py", "-k", "not scheduler"]),
    M("run_id_controller", "batch", "the run id leaves out the run's controller section (issue 20's fifth)",
      [("sim/batch/sweep.py", 'data["controllers"] = {run["controller"]: data["controllers"].get(run["controller"])}',
        'data["controllers"] = {run["controller"]: None}')],
      ["tests/test_run_id.py", "-k", "every_key"]),
    M("run_id_section", "batch", "the run id leaves out the nonlinear section (the stale resume of issue 20)",
      [("sim/batch/sweep.py", "    data[\"files\"] = files\n", "    data[\"files\"] = files\n    data.pop(\"nonlinear\")\n")],
      ["tests/test_run_id.py"]),
    M("numba_stamp_imports", "batch", "the compiled kernels' cache stamp hashes each kernel's own file only",
      [("controllers/numba_cache.py", 'if path not in starts and b"numba" not in path.read_bytes():', "if True:")],
      ["tests/test_numba_cache.py"]),
    M("env_divergence_sign", "envs", "a diverged step is rewarded +penalty in both envs",
      [("sim/envs/quarter.py", "reward = -self.setup.reward.divergence_penalty", "reward = self.setup.reward.divergence_penalty"),
       ("sim/envs/copies.py", "reward[diverged] = -setup.reward.divergence_penalty",
        "reward[diverged] = setup.reward.divergence_penalty")],
      ["tests/test_envs.py", "tests/test_failures.py", "-k", "not check_env"]),
]


def _copy_tree(destination: pathlib.Path, tests_from: str | None) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for name in filter(None, files):
        source = ROOT / name
        if source.is_file():
            target = destination / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    if tests_from:
        shutil.rmtree(destination / "tests")
        archive = subprocess.run(["git", "archive", tests_from, "tests"], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(destination)], input=archive, check=True)


def _apply(tree: pathlib.Path, mutation: Mutation) -> dict:
    """Applies ``mutation`` in ``tree``; returns {path: (original text, original stat)} to undo it."""
    originals = {}
    for path, old, new in mutation.edits:
        file = tree / path
        if path not in originals:
            originals[path] = (file.read_text(), file.stat())
        text = file.read_text()
        if old not in text:
            raise SystemExit(f"mutation {mutation.id}: {path} does not hold {old!r} (the library changed: update it)")
        file.write_text(text.replace(old, new))
    for path, (_, stat) in originals.items():  # a new mtime: no stale bytecode or compiled cache
        os.utime(tree / path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9 * 3600))
    return originals


def _undo(tree: pathlib.Path, originals: dict) -> None:
    for path, (text, stat) in originals.items():
        (tree / path).write_text(text)
        os.utime(tree / path, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def stale(tree: pathlib.Path = ROOT) -> list[str]:
    """'id: path' of every edit whose text ``tree`` no longer holds: the library moved on and the
    mutation would stop the round (tests/test_mutations_apply.py keeps the table current)."""
    return [f"{m.id}: {path}" for m in MUTATIONS for path, old, _ in m.edits
            if not (tree / path).is_file() or old not in (tree / path).read_text()]


def _needs_fresh_cache(tree: pathlib.Path, mutation: Mutation) -> bool:
    return mutation.fresh_numba or any("numba" in (tree / path).read_text() for path, _, _ in mutation.edits)


def _run(tree: pathlib.Path, mutation: Mutation, cache: pathlib.Path, verbose: bool) -> tuple[str, float]:
    environment = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", NUMBA_CACHE_DIR=str(cache), MUJOCO_GL="egl")
    started = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                               *mutation.tests], cwd=tree, env=environment, capture_output=True, text=True,
                              timeout=_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - started
    if verbose:
        print(done.stdout[-3000:], done.stderr[-2000:])
    outcome = {0: "ESCAPED", 1: "caught", 2: "caught (error)", 5: "no tests"}.get(done.returncode,
                                                                                 f"rc {done.returncode}")
    return outcome, time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", metavar="ID", help="mutations whose id starts with one of these")
    parser.add_argument("--tests-from", metavar="REV", help="run the tests/ of git revision REV")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--check", action="store_true", help="check that every mutation finds its text, and exit")
    parser.add_argument("--verbose", action="store_true", help="print each pytest run's tail")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.only or any(m.id.startswith(prefix) for prefix in args.only)]
    if args.list:
        for m in chosen:
            print(f"{m.id:26} {m.area:12} {m.what}")
        return 0
    if args.check:
        missing = stale()
        for line in missing:
            print(f"stale mutation {line}", file=sys.stderr)
        print(f"{len(MUTATIONS) - len({line.split(':')[0] for line in missing})} of {len(MUTATIONS)} mutations apply")
        return 1 if missing else 0
    if not chosen:
        print(f"bench/mutations.py: no mutation id starts with {args.only}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="mutations-") as folder:
        tree = pathlib.Path(folder) / "tree"
        _copy_tree(tree, args.tests_from)
        shared_cache = pathlib.Path(folder) / "numba-cache"
        caught = 0
        print(f"{len(chosen)} mutations, tests from {args.tests_from or 'the working tree'}")
        for i, mutation in enumerate(chosen):
            originals = _apply(tree, mutation)
            cache = pathlib.Path(folder) / f"numba-cache-{i}" if _needs_fresh_cache(tree, mutation) else shared_cache
            try:
                outcome, seconds = _run(tree, mutation, cache, args.verbose)
            finally:
                _undo(tree, originals)
            caught += outcome.startswith("caught") or outcome == "timeout"
            print(f"{mutation.id:26} {mutation.area:12} {outcome:15} {seconds:6.1f} s  {mutation.what}", flush=True)
        print(f"caught {caught} of {len(chosen)} ({caught / len(chosen):.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
