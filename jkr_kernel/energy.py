"""Energy bookkeeping: names and assembly of the kernel's energy vector.

kinetic  = translational + rotational
stored   = normal (JKR U(delta) with U(0) = 0, or Hertz) + sliding + rolling + twisting springs
           + gravity potential (-sum m g.x, only with gravity)
dissipated = breaking + formation + rolling + sliding + twisting + damping
total    = kinetic + stored + dissipated   (constant up to the integrator's O(dt^2) error)

* breaking: everything a contact stores (normal + tangential springs) when it breaks at
  delta = -delta_c (JKR; at -delta_p = -4^(-2/3) delta_0 with ``Effects(breaking="load")``,
  where the normal part is U(-delta_p) = 0.4620 F_c delta_c instead of 0.9355 F_c delta_c) or
  separates (Hertz).
* formation: minus the normal energy a contact starts with. Contacts are made at the first step
  with delta >= 0, i.e. slightly after touching, so the grains miss the attractive work between
  delta = 0 and that delta; booking it keeps the total closed. It is O(F_c v dt) per contact
  (0.1-1 % of the breaking energy at the recommended dt) and tends to zero with dt.
* rolling / sliding / twisting: spring energy released by pointer corrections (exactly the
  difference of the stored spring energies before and after the correction). In Hertz mode
  "sliding" is the energy released by Coulomb truncation of the history spring.
* damping: integral of eta v_n^2 dt (and gamma_t |v_t|^2 dt in Hertz mode), with the
  velocities the force was evaluated with (half-step velocities).
"""
from __future__ import annotations

import numpy as np

VECTOR_NAMES = ("kinetic_translational", "kinetic_rotational", "potential_gravity",
                "stored_normal", "stored_sliding", "stored_rolling", "stored_twisting",
                "dissipated_breaking", "dissipated_formation", "dissipated_rolling",
                "dissipated_sliding", "dissipated_twisting", "dissipated_damping")


def energy_dict(vec: np.ndarray) -> dict[str, float]:
    """Turn the kernel's 13-vector into the bookkeeping dict with the sums [J]."""
    e = {name: float(v) for name, v in zip(VECTOR_NAMES, vec)}
    e["kinetic"] = e["kinetic_translational"] + e["kinetic_rotational"]
    e["stored"] = (e["stored_normal"] + e["stored_sliding"] + e["stored_rolling"]
                   + e["stored_twisting"] + e["potential_gravity"])
    e["dissipated"] = (e["dissipated_breaking"] + e["dissipated_formation"]
                       + e["dissipated_rolling"] + e["dissipated_sliding"]
                       + e["dissipated_twisting"] + e["dissipated_damping"])
    e["total"] = e["kinetic"] + e["stored"] + e["dissipated"]
    e["scale"] = float(np.sum(np.abs(vec)))
    return e
