"""Small scenes shared by the tests."""

import numpy as np

from rockimpact import At, ParticleState

#: A scene file of the coupled impact on a 1 m x 1 m x 0.5 m stratum of the paper's grains
#: (about 1,000) in a 0.5 m far field, a 60 kg block from 1 m at 20 degrees.
SMALL_SCENE = """
height = 1.0
theta0 = 20.0
block_radius = 0.2
block_mass = 60.0
dem_width = 1.0
dem_depth = 0.5
thickness = 0.5
element_size = 0.5
equilibrium_time = 0.01
max_time = 0.03
"""


def two_grains(radius, density, gap, v_rel, rotation=True):
    """Two equal grains on the x axis, ``gap`` [m] apart, approaching at ``v_rel`` [m/s]."""
    x = radius + 0.5 * gap
    return ParticleState.spheres([[-x, 0, 0], [x, 0, 0]], radius, density,
                                 velocity=[[0.5 * v_rel, 0, 0], [-0.5 * v_rel, 0, 0]],
                                 rotation=rotation)


def collide(sim, radius, t_end):
    """Run a two-grain collision; returns (contact duration, peak overlap, peak force,
    final relative speed). The contact begins and ends at the first and last step where the
    grains overlap, with linear interpolation of the overlap between steps."""
    deltas, forces, times = [], [], []
    while sim.time < t_end:
        sim.run(until=At(step=sim.step + 1))
        order = np.argsort(sim.particles.ids)
        x = sim.particles.position[order]
        deltas.append(2 * radius - np.linalg.norm(x[1] - x[0]))
        forces.append(np.linalg.norm(sim.particles.force[order][0]))
        times.append(sim.time)
    deltas, times = np.array(deltas), np.array(times)
    on = np.flatnonzero(deltas > 0)
    a, b = on[0], on[-1]
    t_in = times[a - 1] + (times[a] - times[a - 1]) * (-deltas[a - 1]) / (deltas[a] - deltas[a - 1])
    t_out = times[b] + (times[b + 1] - times[b]) * deltas[b] / (deltas[b] - deltas[b + 1])
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    return t_out - t_in, deltas.max(), max(forces), float(np.linalg.norm(v[1] - v[0]))


def lattice_assembly(n_side, radius, spacing, density=2690.0, speed=1.0, seed=0,
                     polydisperse=0.2, rotation=True):
    """Grains on a cubic lattice with random radii and random velocities [m/s]."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * spacing + spacing
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    r = radius * (1 + polydisperse * (rng.random(len(x)) - 0.5))
    v = rng.normal(size=x.shape) * speed
    return ParticleState.spheres(x, r, density, velocity=v, rotation=rotation)
