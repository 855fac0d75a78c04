"""Generated initial particles are numbered along a Morton curve, every per-particle field with them."""
import numpy as np
import yaml

from dtfehydro.config import resolve
from dtfehydro.ics.generators import GENERATORS
from dtfehydro.morton import morton_order
from dtfehydro.simulation.initial import initial_snapshot

CONFIG = """
MetaData: {run_name: order}
Snapshots: {delta_time: 0.1}
TimeIntegration: {time_end: 0.1}
Hydro: {scheme: dtfe}
InitialConditions:
  generator: sedov
  parameters: {glass_n: 300, tiles: 1}
"""


def test_generated_particles_follow_the_curve_with_their_fields():
    cfg = resolve(yaml.safe_load(CONFIG), GENERATORS)
    raw = GENERATORS["sedov"].build(cfg["InitialConditions"]["parameters"], cfg)
    snap = initial_snapshot(cfg)
    order = morton_order(raw.positions)
    assert not np.array_equal(order, np.arange(len(order)))  # the generator's own order is another one
    assert np.array_equal(snap.ids, np.arange(len(raw.ids)))
    assert np.array_equal(morton_order(snap.positions), np.arange(len(order)))
    for name in ("positions", "velocities", "masses", "internal_energy"):
        assert np.array_equal(getattr(snap, name), getattr(raw, name)[order]), name
