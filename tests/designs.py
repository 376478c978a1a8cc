"""Seeded in-domain designs across the design space (shared by the tests and
``benchmarks/stability.py``).

Each design is the reference template with: a size from 14 to 40 (pitch diameter ``2.54 size``
mm), a ratio from 30 to 160, two or three lobes (``z2 - z1 = lobes``, ``z1 = ratio * lobes``,
at most 320), the cosine or the ellipse model (the ellipse has two lobes), ``kappa`` from 0.9
to 1.3, and the reference tooth scaled with the module and perturbed by a few per cent (the
concave-arc offsets derived so that the profile stays exactly G1). A draw that the template
validation refuses is drawn again: every design returned is valid input.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"
M_REF = 0.3175


def _base() -> dict:
    from gearcad.files.templates import read_toml

    return read_toml(REFERENCE)


def make_template(size: float, ratio: int, lobes: int, model: str, kappa: float,
                  perturb: dict | None = None, name: str = "design") -> dict:
    """The template of one design (see the module docstring); ``perturb``: factors on the
    scaled tooth lengths and an increment of ``delta_L_deg``."""
    t = copy.deepcopy(_base())
    z1 = int(ratio * lobes)
    z2 = z1 + lobes
    m = round(2.54 * size / z1, 6)
    t["name"] = name
    t["gear"] = {"module": m, "z_flexspline": z1, "z_circular_spline": z2}
    t["wave_generator"] = {"model": model, "lobes": lobes, "kappa": float(kappa)}
    tooth = dict(t["tooth"])
    f = m / M_REF
    p = perturb or {}
    for k in ("ha", "h", "ds", "rho_a", "rho_f", "la", "Xa", "lf", "Xf", "hl"):
        tooth[k] = round(tooth[k] * f * p.get(k, 1.0), 7)
    tooth["delta_L_deg"] = tooth["delta_L_deg"] + p.get("delta_L_deg", 0.0)
    tooth["derive_offsets"] = True
    t["tooth"] = tooth
    return t


def random_template(rng: np.random.Generator, name: str) -> dict:
    lobes = int(rng.choice([2, 3]))
    ratio_max = 160 if lobes == 2 else 106          # z1 <= 320
    ratio = int(rng.integers(30, ratio_max + 1))
    model = "cosine" if lobes == 3 else str(rng.choice(["cosine", "ellipse"]))
    perturb = {k: float(rng.uniform(0.97, 1.03)) for k in ("ha", "h", "ds", "rho_a", "rho_f",
                                                           "la", "Xa")}
    perturb["hl"] = float(rng.uniform(0.8, 1.2))
    perturb["delta_L_deg"] = float(rng.uniform(-1.0, 1.0))
    return make_template(size=float(rng.uniform(14, 40)), ratio=ratio, lobes=lobes, model=model,
                         kappa=float(rng.uniform(0.9, 1.3)), perturb=perturb, name=name)


def random_designs(n: int, seed: int = 0, tries: int = 20) -> list:
    """``n`` valid designs (Design objects) drawn with ``seed``."""
    from gearcad.core.design import design_from_dict
    from gearcad.core.errors import DesignError

    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        for _ in range(tries):
            t = random_template(rng, f"s{seed}-{i:03d}")
            try:
                out.append(design_from_dict(t))
                break
            except DesignError:
                continue
        else:
            raise RuntimeError(f"no valid design in {tries} draws")
    return out


def corner_designs() -> list:
    """Designs at the corners of the domain: three lobes, the ellipse model, kappa 0.9 and
    1.3, z1 = 80 and 320, small and large sizes."""
    from gearcad.core.design import design_from_dict

    spec = [  # size, ratio, lobes, model, kappa
        (20, 80, 2, "cosine", 1.0), (20, 40, 2, "cosine", 1.3), (14, 40, 2, "ellipse", 0.9),
        (40, 160, 2, "cosine", 1.0), (32, 160, 2, "ellipse", 1.3), (25, 100, 3, "cosine", 1.0),
        (20, 54, 3, "cosine", 1.3), (17, 30, 2, "cosine", 0.9), (40, 106, 3, "cosine", 0.9),
        (14, 60, 2, "ellipse", 1.2), (32, 30, 3, "cosine", 1.1), (25, 120, 2, "cosine", 1.25),
    ]
    return [design_from_dict(make_template(*s, name=f"corner-{i:02d}"))
            for i, s in enumerate(spec)]
