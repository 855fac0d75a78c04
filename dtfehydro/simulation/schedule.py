"""When a run writes what: snapshot times, the time step that lands on them, statistics and checkpoints."""
import numpy as np


def output_times(t_begin, first, delta, t_end):
    """All snapshot times of a run from t_begin: first + k delta before t_end, then t_end itself.

    Parameters
    ----------
    t_begin, t_end : float
        Start and end of the run.
    first, delta : float
        ``Snapshots:time_first`` and ``Snapshots:delta_time``.

    Returns
    -------
    list of float
        Ascending times, the last one t_end.
    """
    k = np.arange(int(np.floor((t_end - first) / delta + 1e-9)) + 1)
    tol = _tolerance(t_end)
    times = [float(t) for t in first + k * delta if t >= t_begin - tol and t < t_end - tol]
    return times + [t_end]


def _tolerance(t):
    """Times closer than this to t are t (round-off)."""
    return 1e-12 * max(1.0, abs(t))


def step_towards(dt, remaining):
    """(dt, land): the step that lands on an output time ``remaining`` ahead when dt reaches it (to 1e-6),
    two equal steps instead of a sliver when it is less than 2 dt ahead, else dt itself."""
    land = remaining <= dt * (1.0 + 1e-6)
    if land:
        dt = remaining
    elif remaining < 2.0 * dt:
        dt = 0.5 * remaining
    return dt, land


class Schedule:
    """The pending snapshot times and the next statistics and checkpoint times of a run.

    Parameters
    ----------
    cfg : dict
        The resolved config.
    t : float
        The current time.
    info : dict
        The checkpoint information (``next_statistics_time``, ``next_checkpoint_time``); {} for a new run.
    restarted : bool
        A restart continues after the outputs of its checkpoint's step.
    """

    def __init__(self, cfg, t, info, restarted):
        ti, sn = cfg["TimeIntegration"], cfg["Snapshots"]
        times = output_times(ti["time_begin"], sn["time_first"], sn["delta_time"], ti["time_end"])
        # a checkpoint is written after the outputs of its step, so a restart continues after its time, and
        # after a time that only rounding puts past it (3 x 0.1 for a run that ended at 0.3)
        self.outputs = [x for x in times if x > t + _tolerance(t)] if restarted else times
        self.statistics_dt = cfg["Statistics"]["delta_time"]
        self.next_statistics = float(info.get("next_statistics_time", t))
        self.checkpoint_dt = cfg["Restarts"]["delta_time"]
        self.next_checkpoint = (float(info.get("next_checkpoint_time", t + self.checkpoint_dt))
                                if self.checkpoint_dt > 0 else np.inf)

    def output_now(self, t):
        """Is the next snapshot time t itself (to round-off)?"""
        return bool(self.outputs) and abs(self.outputs[0] - t) <= _tolerance(t)

    def statistics_due(self, t):
        """Is a statistics line due at time t (every step when Statistics:delta_time is 0)?"""
        return self.statistics_dt == 0 or t >= self.next_statistics - 1e-12

    def statistics_written(self, t):
        self.next_statistics = t + self.statistics_dt

    def checkpoint_written(self, t):
        """Advance the next scheduled checkpoint time past t."""
        while self.next_checkpoint <= t:
            self.next_checkpoint += self.checkpoint_dt
