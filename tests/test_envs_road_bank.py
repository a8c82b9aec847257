"""The road table's two ways of reading every copy's step (sim.envs.road_bank): views of one block while every
copy is at the same step, gathers once copies restarted apart; each checked against the roads themselves."""

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")


def test_aligned_and_scattered_copies_read_their_own_steps(monkeypatch):
    from sim.envs import road_bank
    from sim.envs.road_bank import RoadBank
    from sim.roads.base import BumpRoad, StepRoad
    from sim.roads.profiles import SineRoad

    h, columns = 1e-3, 12
    roads = [StepRoad(0.1, 0.002, 0.05), BumpRoad(-0.05, 0.004, 10.0, 1.0), SineRoad(0.01, 30.0)]
    clock = np.concatenate([[0.0], np.cumsum(np.full(columns - 1, h))])
    monkeypatch.setattr(road_bank, "STAGING_BYTES", 2 * road_bank.BYTES_PER_VALUE * columns)  # 2 copies a write
    bank = RoadBank(3, columns, 1, h)
    steps = np.zeros(3, dtype=int)  # each copy's step, kept here by hand
    on = list(roads)

    def check():
        height, rate, drive = bank.now()
        for copy in range(3):
            k = steps[copy]
            w, w_dot = on[copy].height(clock)[k], on[copy].rate(clock)[k]
            ahead = on[copy].height(clock)[min(k + 1, columns - 1)]
            assert (height[copy, 0], rate[copy, 0]) == (w, w_dot), (copy, k)
            assert drive[copy, 0] == 2.0 * (ahead - w - w_dot * h) / (h * h)

    def advance(times):
        for _ in range(times):
            check()
            bank.advance()
            np.minimum(steps + 1, columns - 1, out=steps)

    bank.set_many([2, 0, 1], [roads[2], roads[0], roads[1]])  # all start together, in two writes: aligned
    advance(columns + 2)  # past the end: every copy holds its last step
    on[1] = roads[2]
    bank.set(1, roads[2])  # one copy restarts alone: the copies' steps differ
    steps[1] = 0
    advance(4)
    on[0] = roads[1]
    bank.set(0, roads[1])
    steps[0] = 0
    advance(2)  # still apart: copy 1 is two steps ahead of copy 0, copy 2 at its end
    for copy, road in enumerate(roads):  # all restart: aligned again
        bank.set(copy, road)
        on[copy] = road
    steps[:] = 0
    advance(columns + 1)
    check()
