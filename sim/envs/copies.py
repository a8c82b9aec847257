"""What every batched environment shares: N copies of one vehicle, each with its own episode.

``CopiesEnv`` is the ``gymnasium.vector.VectorEnv`` bookkeeping of the batched environment
(``sim.envs.vector.BatchedVehicleEnv``, every vehicle): seeds, reset masks, the observation's
history, rewards, termination on divergence, truncation at the episode's length and Gymnasium's
three autoreset modes. A subclass advances its physics and starts its copies' episodes:

* ``_advance(forces)``: every copy one policy period on with ``forces`` (N copies x stations,
  N); returns (diverged per copy, each copy's frame, the reward's terms per copy);
* ``_start_copies(index, draws)``: copies ``index`` at rest on their drawn (road, plant); returns
  their first frames;
* ``_times()``: each copy's episode time, s.

A step is ``_core`` (the action to the reward, termination, truncation and info: ``_core_python``'s numpy
operations around ``_advance``, which a subclass may compute otherwise with the same numbers, as the vector
env's compiled step does) and then the autoreset.

Copy i after ``reset(seed=s)`` draws its episodes as the single environment after
``reset(seed=s + i)`` and its autoresets as that environment's ``reset()``.
"""

from __future__ import annotations

import numpy as np

from sim.extras import require

require("rl", "gymnasium", "sim.envs")  # first: without the rl extra, one line naming it
from gymnasium.utils import seeding  # noqa: E402
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

from sim.envs.setup import REWARD_TERMS, Setup  # noqa: E402
from sim.envs.quarter import INFO_KEYS, action_space, check_action, observation_space  # noqa: E402
from sim.errors import ConfigError, UserError  # noqa: E402
from sim.suite.realism import Realism  # noqa: E402

MAX_COPIES = 65536


def vector_arguments(num_envs, render_mode, autoreset_mode) -> AutoresetMode:
    """Checks the arguments every batched environment takes; returns the autoreset mode (UserError if not)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= MAX_COPIES:
        raise UserError(f"num_envs: {num_envs!r} must be an integer in 1..{MAX_COPIES}")
    if render_mode is not None:
        raise UserError(f"render_mode {render_mode!r}: the batched environment does not render; allowed: None "
                        "(gymnasium.make_vec(..., vectorization_mode='sync', render_mode='rgb_array') renders "
                        "each copy)")
    try:
        return AutoresetMode(autoreset_mode)
    except ValueError:
        raise UserError(f"autoreset_mode {autoreset_mode!r}: choose one of "
                        f"{', '.join(m.value for m in AutoresetMode)}") from None


def check_batchable(setup: Setup) -> None:
    """An ideal actuator, perfect sensors and the linear plant, as ``sim.batch`` runs them (ConfigError if not)."""
    if Realism.from_config(setup.config) is not None:
        raise ConfigError(f"{setup.config.source}: the batched environment runs an ideal actuator and perfect "
                          "sensors (actuator.bandwidth_hz, rate_limit_n_s null, sensors.* 0); "
                          "use vectorization_mode='sync' for sim.suite.realism")
    if setup.nonlinear:
        raise ConfigError(f"{setup.config.source}: nonlinear.{setup.nonlinear[0]} is on: the batched environment "
                          "runs the linear plant, as sim.batch does; use vectorization_mode='sync'")


class CopiesEnv(VectorEnv):
    """The bookkeeping of ``num_envs`` copies of ``setup``'s vehicle (module text)."""

    def _init_copies(self, num_envs: int, setup: Setup, autoreset_mode: AutoresetMode) -> None:
        n = self.num_envs = num_envs
        self.setup = setup
        self.single_observation_space = observation_space(setup)
        self.single_action_space = action_space(setup)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = {"autoreset_mode": autoreset_mode}
        self.render_mode = None
        self.autoreset_mode = autoreset_mode
        self.plants = [setup.base_plant] * n
        self._stations = len(setup.stations)
        self._np_randoms: list[np.random.Generator | None] = [None] * n
        self._frames = np.zeros((n, setup.history, len(setup.observation_names)))
        self._force = np.zeros((n, self._stations))
        self._steps = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = False
        self._draw_random = np.random.RandomState()  # re-seeded per episode: roads are drawn at once, kept by none

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise UserError(f"reset options {sorted(options)!r}: only reset_mask is taken")
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise UserError(f"seed: {len(seeds)} seeds for {n} environments")
        if mask is None:
            index = np.arange(n)
        else:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != (n,):
                raise UserError(f"reset_mask must have shape ({n},), got {mask.shape}")
            if not self._started and not mask.all():
                raise UserError("the first reset must reset every environment (reset_mask all true)")
            index = np.flatnonzero(mask)
        for i in index:
            if seeds[i] is not None:
                self._np_randoms[i], _ = seeding.np_random(seeds[i])
        episode_seeds = self._reset_copies(index, [seeds[i] for i in index])
        self._started = True
        self._autoreset[index] = False
        info = self._info(np.zeros((n, self._stations)), np.zeros((len(REWARD_TERMS) + 1, n)))
        info["seed"] = np.zeros(n, dtype=np.int64)
        info["seed"][index] = episode_seeds
        return self._observation(), info

    def step(self, actions):
        if not self._started:
            raise UserError("call reset() before step()")
        n = self.num_envs
        resetting = self._autoreset  # NEXT_STEP: these copies restart now, their actions ignored
        observation, reward, terminated, truncated, done, info, any_resetting = self._core(actions, resetting)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            if any_resetting:  # their reward and info are zeros already (_core)
                index = np.flatnonzero(resetting)
                self._reset_copies(index, [None] * len(index))
                observation = None
            self._autoreset = done
        elif self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            if observation is None:
                observation = self._observation()
            final_obs, final_info = np.full(n, None, dtype=object), np.full(n, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = observation[i]
                final_info[i] = {key: info[key][i] for key in INFO_KEYS}
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"] = final_info
            info["_final_info"] = done.copy()
            index = np.flatnonzero(done)
            self._reset_copies(index, [None] * len(index))
            observation = None
        elif self.autoreset_mode == AutoresetMode.DISABLED:
            self._autoreset = done  # stepping them again is the caller's error (reset with reset_mask)
        if observation is None:
            observation = self._observation()
        return observation, reward, terminated, truncated, info

    def _core(self, actions, resetting: np.ndarray):
        """The step up to the autoreset: (observation or None, reward, terminated, truncated, done, info, whether
        a copy of ``resetting`` restarts now), NEXT_STEP's restarting copies' reward and info already zeros.
        ``_core_python``'s numpy operations; a subclass may compute the same numbers otherwise."""
        return self._core_python(actions, resetting)

    def _core_python(self, actions, resetting: np.ndarray):
        """``_core`` in numpy operations around ``_advance``."""
        setup, n = self.setup, self.num_envs
        fractions = check_action(actions, (n, setup.actions.size))
        if setup.actions.body:  # the body's forces to the corners, within their limits (sim.envs.actions)
            force = setup.actions.forces(fractions)
        else:
            force = fractions * setup.force_scale_n
        resetting = resetting.copy()
        any_resetting = bool(resetting.any())
        if any_resetting:
            force[resetting] = 0.0
        self._force = force
        with np.errstate(over="ignore", invalid="ignore"):
            diverged, frame, terms = self._advance(force)
            self._steps += 1
        if any_resetting:
            diverged &= ~resetting
        reward = terms.sum(axis=0)
        any_diverged = bool(diverged.any())  # the masked writes below change nothing without a diverged copy
        if any_diverged:
            reward[diverged] = -setup.reward.divergence_penalty
            terms[:, diverged] = 0.0
            penalty = np.where(diverged, reward, 0.0)
            frame[diverged] = 0.0
        else:
            penalty = np.zeros(n)
        if setup.history > 1:  # the oldest frame out, the others one place on
            self._frames[:, :-1] = self._frames[:, 1:].copy()
        self._frames[:, -1] = frame
        if any_diverged:
            self._frames[diverged] = 0.0
        terminated = diverged
        truncated = ~diverged & (self._steps >= setup.steps) & ~resetting
        done = terminated | truncated
        info = self._info(force, np.concatenate([terms, penalty[None]]))
        if any_resetting and self.autoreset_mode == AutoresetMode.NEXT_STEP:
            reward[resetting] = 0.0
            for key in INFO_KEYS:
                info[key][resetting] = 0.0
        return None, reward, terminated, truncated, done, info, any_resetting

    # -- the copies ---------------------------------------------------------------------------
    def _reset_copies(self, index: np.ndarray, seeds: list) -> list[int]:
        """Starts a new episode in each copy of ``index``: its draws, at rest on its road."""
        episode_seeds, draws = [], []
        for i, seed in zip(index, seeds):
            if seed is None:
                if self._np_randoms[i] is None:
                    self._np_randoms[i], _ = seeding.np_random()
                seed = int(self._np_randoms[i].integers(2**32))
            episode_seeds.append(seed)
            self._draw_random.seed(seed)  # RandomState(seed)'s stream, without building one (100 us each)
            draws.append(self.setup.draw(self._draw_random))
        self._force[index] = 0.0
        self._steps[index] = 0
        frames = self._start_copies(index, draws)
        self._frames[index] = frames[:, None, :]
        return episode_seeds

    def _observation(self) -> np.ndarray:
        return self._frames.reshape(self.num_envs, -1).astype(np.float32)

    def _info(self, force: np.ndarray, terms: np.ndarray) -> dict:
        terms = np.array(terms, dtype=float)  # one copy, whose rows the info holds (its callers' arrays are fresh)
        info = {f"reward_{t}": terms[j] for j, t in enumerate(REWARD_TERMS)}
        info["reward_divergence"] = terms[len(REWARD_TERMS)]
        force = np.asarray(force, dtype=float)
        info["force_n"] = force[:, 0].copy() if self._stations == 1 else force.copy()
        info["time_s"] = self._times()
        present = np.ones(self.num_envs, dtype=bool)
        for key in INFO_KEYS:
            info[f"_{key}"] = present.copy()
        return info

    def close_extras(self, **kwargs):
        pass
