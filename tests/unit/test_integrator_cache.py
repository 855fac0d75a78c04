"""The integrator's cached geometry and auxiliary fields belong to one state object: a new state never inherits them,
even when it takes the memory (the id) of a state that was dropped (the cause of an intermittent KeyError in the
memory probe of ``bench step --memory``)."""
from dtfehydro.bench.flows import random_flow
from dtfehydro.integrator import Integrator
from dtfehydro.schemes.dtfe import VOLUME_OFFSET, DTFEScheme
from dtfehydro.units import GAMMA_ATOMIC


def test_a_new_state_at_the_id_of_a_dropped_one_gets_its_own_fields():
    integ = Integrator(DTFEScheme(GAMMA_ATOMIC))
    old = random_flow(300, 3, 1)
    integ.step(old, integ.timestep(old))
    old.step, old.t = 0, 0.0  # the key a fresh state has
    integ.prepare(old)
    address = id(old)
    del old
    for seed in range(200):  # CPython soon reuses the address, unless the integrator still holds the state
        new = random_flow(300, 3, 2 + seed)
        if id(new) == address:
            break
    integ.step(new, integ.timestep(new))
    assert VOLUME_OFFSET in new.aux
