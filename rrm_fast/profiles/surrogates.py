"""Surrogates for the seven surfaces of Kane, Riahi & Do (2021), Table 1-2.

The paper gives only the MPD and a description of each surface; its profiles are not
public. Each surrogate here is a synthetic profile (:func:`synthetic_profile`) with the
paper's MPD and a texture type its description implies: negative skew (plateaux and
pores) for the porous asphalt A and the very thin asphalt concretes M1, M2; positive skew
(standing chippings) for the calcined-bauxite dressing F; mildly positive for the
semi-coarse asphalt concretes E1, E2; a tiny smooth texture for Tile. **They are
surrogates, not measurements**: use them to explore trends, never as the paper's data.
"""

from __future__ import annotations

from dataclasses import dataclass

from rrm_fast.errors import ProfileError
from rrm_fast.profiles.profile import Profile
from rrm_fast.profiles.synth import synthetic_profile

__all__ = ["SurrogateSpec", "SURROGATES", "surrogate"]


@dataclass(frozen=True)
class SurrogateSpec:
    """Recipe of one surrogate surface.

    Attributes
    ----------
    name : str
        The paper's label.
    description : str
        The paper's description.
    mpd : float
        The paper's MPD [m].
    skewness : float
        Target Rsk [1], from the texture type.
    spectral_slope : float
        PSD exponent in wavenumber [1].
    band : (float, float)
        Shortest and longest textured wavelength [m].
    rationale : str
        Why this texture type.
    """

    name: str
    description: str
    mpd: float
    skewness: float
    spectral_slope: float
    band: tuple
    rationale: str


SURROGATES = {
    s.name: s
    for s in (
        SurrogateSpec("Tile", "smooth", 0.02e-3, 0.0, -2.0, (1e-3, 10e-3),
                      "a tile: tiny, smooth, symmetric texture"),
        SurrogateSpec("E1", "semi-coarse asphalt concrete", 0.27e-3, 0.3, -2.0, (1e-3, 30e-3),
                      "dense-graded mix: aggregate tops slightly proud of the mortar"),
        SurrogateSpec("E2", "semi-coarse asphalt concrete", 0.53e-3, 0.2, -2.0, (1e-3, 30e-3),
                      "dense-graded mix, coarser: near-symmetric, mildly positive"),
        SurrogateSpec("A", "porous asphalt concrete", 0.34e-3, -1.0, -2.0, (2e-3, 30e-3),
                      "porous mix: a flat top surface cut by pores (strongly negative)"),
        SurrogateSpec("M2", "very thin asphalt concrete", 0.35e-3, -0.6, -2.0, (1.5e-3, 20e-3),
                      "gap-graded thin layer: plateaux with voids (negative)"),
        SurrogateSpec("F", "high-friction dressing (calcined bauxite chippings in resin)", 0.69e-3, 1.0, -2.0,
                      (1e-3, 10e-3), "small hard chippings standing out of resin (positive)"),
        SurrogateSpec("M1", "very thin asphalt concrete", 0.69e-3, -0.6, -2.0, (2e-3, 25e-3),
                      "gap-graded thin layer, coarser: plateaux with voids (negative)"),
    )
}


def surrogate(name, length=0.2, dx=5e-5, seed=1) -> Profile:
    """A synthetic stand-in for one of the paper's surfaces (not a measurement).

    Parameters
    ----------
    name : str
        One of ``Tile, E1, E2, A, M2, F, M1``.
    length : float
        Profile length [m] (0.2 m: two ISO segments).
    dx : float
        Spacing [m].
    seed : int
        Random seed.

    Returns
    -------
    Profile
        MPD equal to the paper's (as :func:`texture_measures` computes it), skewness
        of the texture type; ``source`` says it is a surrogate.
    """
    try:
        spec = SURROGATES[name]
    except KeyError:
        raise ProfileError(f"no surrogate {name!r}; choose one of {', '.join(SURROGATES)}.") from None
    p = synthetic_profile(
        length, dx, mpd=spec.mpd, skewness=spec.skewness, spectral_slope=spec.spectral_slope,
        band=spec.band, seed=seed, name=spec.name,
    )
    source = (f"SURROGATE (synthetic, not a measurement) for Kane et al. 2021 surface {spec.name} "
              f"({spec.description}): {spec.rationale}; {p.source}")
    return Profile(z=p.z, dx=p.dx, name=spec.name, source=source, sha256=p.sha256)
