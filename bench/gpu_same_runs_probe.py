"""Two runs of the same settings on a GPU, and the skip's two settings, compared as
test_wetted_contacts' clear-surface test compares them (max difference of f_contact against the
largest value): is a difference the skip's, or the card's run-to-run spread?"""
import sys

import numpy as np

sys.path.insert(0, "test")
from test_wetted_contacts import box, tank_with  # noqa: E402

from ice_melt_sim.solver import Simulation  # noqa: E402

for model in ("tait", "dfsph"):
    def make(model=model):
        s = tank_with(box("cube", "ice", (0.04, 0.04, 0.04), (0, 0, 0.02), 273.15), 2, pressure_model=model)
        s["contact"]["stiffness_scaling"] = "body"
        return s
    runs = {}
    for name, skip in (("on", True), ("on again", True), ("off", False)):
        sim = Simulation(make(), device=sys.argv[1] if len(sys.argv) > 1 else "cuda:0")
        sim.solver.skip_clear_films = skip
        sim.step(25)
        runs[name] = (sim.state.x.numpy().copy(), sim.solver.rigid.f_contact.numpy().copy())
    for other in ("on again", "off"):
        dx = np.abs(runs["on"][0] - runs[other][0]).max()
        df = np.abs(runs["on"][1] - runs[other][1]).max() / np.abs(runs[other][1]).max()
        print(f"{model}: on vs {other}: max |dx| {dx:.3g} m, max |df| / max |f| {df:.3g}")
