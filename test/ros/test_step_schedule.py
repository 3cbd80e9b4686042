"""The step schedule: late ticks take the steps they owe (a few at most), so a node busy with
requests keeps its rate; a rate that cannot be kept gets one step a tick."""

from cellworld_ros.ros.schedule import MAX_STEPS_PER_TICK, StepSchedule


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def ticks(schedule, clock, times) -> list[int]:
    out = []
    for t in times:
        clock.now = 100.0 + t
        out.append(schedule.steps_due())
    return out


def test_ticks_on_time_take_one_step_each():
    clock = Clock()
    schedule = StepSchedule(200.0, clock)
    assert ticks(schedule, clock, [0.005 * k for k in range(1, 41)]) == [1] * 40


def test_a_late_tick_takes_the_steps_it_owes_and_the_rate_holds():
    clock = Clock()
    schedule = StepSchedule(200.0, clock)
    # ticks every 5 ms, but the 4th and 9th come 10 ms late (the executor answered requests)
    times = [0.005, 0.010, 0.015, 0.030, 0.035, 0.040, 0.045, 0.050, 0.065, 0.070]
    steps = ticks(schedule, clock, times)
    assert steps == [1, 1, 1, 3, 1, 1, 1, 1, 3, 1]
    assert sum(steps) == 14  # 70 ms at 200 Hz


def test_a_rate_that_cannot_be_kept_gets_one_step_a_tick():
    clock = Clock()
    schedule = StepSchedule(5000.0, clock)  # flat out: each tick 1 ms apart, 5 steps due
    assert ticks(schedule, clock, [0.001 * k for k in range(1, 21)]) == [1] * 20
    assert MAX_STEPS_PER_TICK < 5


def test_restart_forgets_what_was_owed():
    clock = Clock()
    schedule = StepSchedule(200.0, clock)
    clock.now += 0.015  # three steps due
    schedule.restart()  # e.g. the node was paused
    clock.now += 0.005
    assert schedule.steps_due() == 1


def test_steps_slower_than_the_rate_never_make_a_tick_take_owed_steps():
    clock = Clock()
    # flat out: a step takes 0.5 ms, two and a half periods (fewer than MAX_STEPS_PER_TICK)
    schedule = StepSchedule(5000.0, clock)
    steps, t = [], 0.0
    for _ in range(20):
        clock.now = 100.0 + t
        n = schedule.steps_due(step_s=0.0005)
        steps.append(n)
        t += n * 0.0005 + 0.00005  # the tick's steps, then the executor's turn
    assert steps == [1] * 20  # without the step time: 1, 1, 3, 1, 2, ... (owed steps)
