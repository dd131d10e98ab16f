"""Units, long names, descriptions and flags of every output variable, declared once.

:func:`annotate` copies these declarations onto a Dataset; ``rrm_fast.simulate`` and the
sweep's NetCDF writer both use it, so a variable reads the same wherever it appears.
Units are UDUNITS strings.
"""

from __future__ import annotations

from .params import PARAMETERS

#: Longest long_name [characters]: a plot labels an axis with it (xarray's ``.plot()``:
#: long_name [units]), and a longer one is clipped; the detail goes in DESCRIPTIONS.
LONG_NAME_MAX = 50

# name: (units, long_name)
VARIABLES: dict[str, tuple[str, str]] = {
    "crr": ("1", "rolling resistance coefficient Crr"),
    "crr_std": ("1", "standard deviation of Crr_n"),
    "crr_sem": ("1", "standard error of the mean Crr"),
    "crr_dissipation": ("1", "dissipated energy per distance rolled / W"),
    "dissipation_t": ("J", "energy dissipated in each step"),
    "energy_t": ("J", "elastic energy in the window after each step"),
    "locked_steps": ("1", "wedge-locked element-steps"),
    "status": ("1", "cell status"),
    "crr_moment": ("1", "Crr of the pressure moment about the axle"),
    "contact_fraction": ("1", "mean fraction of rubber slots in contact"),
    "delta_mean": ("m", "mean vertical position of the tire, delta"),
    "crr_t": ("1", "rolling resistance coefficient per step, Crr_n"),
    "delta_t": ("m", "vertical tire position at each step, delta_n"),
    "load_t": ("N", "sum of the element normal forces F_k at each step"),
    "x": ("m", "tire-centre position along the profile, c_n dx"),
    "half_slots": ("1", "half window k_a: slots k = -k_a..k_a"),
    "n_avg": ("1", "number of averaging steps"),
    "n_warm": ("1", "number of warm-up steps discarded"),
    "sem_block": ("1", "block length of the batch means of crr_sem"),
    "profile": ("", "road profile name"),
    "profile_set": ("", "set of road profiles the profile belongs to"),
    "mpd": ("m", "mean profile depth (ISO 13473-1)"),
    "etd": ("m", "estimated texture depth, 0.2 mm + 0.8 MPD"),
    "rq": ("m", "root-mean-square profile height Rq"),
    "rsk": ("1", "profile skewness Rsk"),
    "rku": ("1", "profile kurtosis Rku"),
    "rms_slope": ("1", "root-mean-square profile slope"),
    "dx": ("m", "profile spacing"),
    "length": ("m", "profile length"),
    "sha256": ("", "SHA-256 of the cleaned heights and spacing"),
    "z": ("m", "cleaned road profile heights (NaN-padded)"),
    "n_samples": ("1", "number of samples of the profile"),
    "mpd_spacing": ("m", "interval MPD was computed at (ISO 13473-1)"),
    "cleaning_touched": ("1", "samples each cleaning step touched"),
    "cleaning_step": ("", "cleaning step of the profile reader"),
    "texture_note": ("", "why a profile's texture is undefined or qualified"),
    "error": ("", "error of a failed cell, 'Class: message'"),
    "warning": ("", "warnings of a cell, joined with '; '"),
    "error_type": ("", "exception class of a failed cell"),
    # the areal (3-D) model (rrm_fast.areal) and areal sweeps
    "crr_row": ("1", "each tread row's share of Crr"),
    "load_row": ("N", "mean normal load carried by each tread row"),
    "row": ("1", "tread row index, across the tread"),
    "y": ("m", "row centre across the tread"),
    "n_rows": ("1", "number of tread rows (1 for a line)"),
    "row_width": ("m", "width of one tread row, width / n_rows"),
    "dy": ("m", "row spacing of an areal strip across travel"),
    # self-heating sweeps (rubber.self_heating; rrm_fast.heating, MODEL.md "Self-heating")
    "tread_temperature": ("K", "steady tread temperature T"),
    "self_heating_power": ("W", "power dissipated in the tread at T"),
    "self_heating_residual": ("K", "miss of the heat balance, T - T_ambient - P / h_c"),
    "self_heating_iterations": ("1", "simulations the heat balance ran"),
    "self_heating_converged": ("1", "1 if the heat balance met its tolerance, 0 if not"),
}

#: What a short long_name leaves out, as the variable's ``description`` attribute.
DESCRIPTIONS: dict[str, str] = {
    "crr": "mean of Crr_n over the averaging steps (Eq. 4)",
    "crr_std": "population standard deviation of Crr_n over the averaging steps",
    "crr_sem": "standard error of the mean Crr, batch means over blocks of sem_block steps",
    "crr_dissipation": "dissipated energy per distance rolled / W (energy audit of Eq. 4)",
    "dissipation_t": "energy dissipated in each step (dampers and released states)",
    "locked_steps": "wedge-locked element-steps in the averaging range (1 - mu s <= 0)",
    "crr_moment": "rolling resistance of the asymmetric pressure about the axle, "
                  "sum F h'(xi) / W",
    "crr_t": "rolling resistance coefficient at each step, Crr_n (NaN where wedge-locked)",
    "sem_block": "block length of the batch means behind crr_sem [steps]",
    "rq": "root-mean-square height about the mean; needs no ISO segment (kept when MPD is "
          "undefined)",
    "rsk": "skewness mean(z^3) / Rq^3; needs no ISO segment (kept when MPD is undefined)",
    "rku": "kurtosis mean(z^4) / Rq^4; needs no ISO segment (kept when MPD is undefined)",
    "rms_slope": "root-mean-square of the first differences dz/dx; needs no ISO segment "
                 "(kept when MPD is undefined)",
    "sha256": "SHA-256 checksum of the cleaned profile heights and spacing",
    "mpd_spacing": "ISO 13473-1 resampling interval the MPD was computed at (0.5 or 1 mm "
                   "from the data, or the profile entry's spacing)",
    "cleaning_touched": "samples each cleaning step touched (dropouts filled, spikes "
                        "replaced, ...)",
    "cleaning_step": "cleaning step of the profile reader (rrm_fast.profiles.CLEANING_STEPS)",
    "texture_note": "why a profile's texture measures are undefined, or what qualifies "
                    "them (MPD from fewer than half of the ISO segments, at an interval "
                    "that is not ISO's), and what to change (empty when all are defined "
                    "and plain)",
    "error": "error of a failed cell, 'Class: message' (empty when it ran)",
    "warning": "every distinct warning of a cell in the order raised, joined with '; ' "
               "(coarse window, implausible input or Crr, ...; a self-heating balance that "
               "did not converge first), empty when none",
    "error_type": "exception class of a failed cell (empty when it ran)",
    "crr_row": "each tread row's share of Crr, Eq. 4 summed over the row's elements (sums "
               "over rows to crr)",
    "load_row": "mean normal load carried by each tread row (sums over rows to W)",
    "y": "row centre across the tread, from the tire's mid-plane",
    "dy": "row spacing of an areal strip across travel (NaN for a line)",
    "tread_temperature": "steady tread temperature T where the dissipated power equals "
                         "h_c (T - T_ambient)",
    "self_heating_power": "power dissipated in the tread at that temperature, "
                          "crr_dissipation W V",
}
# The model parameters as coordinates: units and long names from the registry.
VARIABLES.update({name: (p.unit or "", p.long_name) for name, p in PARAMETERS.items()})

# Status flags of a simulation; the sweep adds "failed" for cells that raised.
STATUS_OK = 0
STATUS_WEDGE_LOCKED = 1
STATUS_FAILED = 2
STATUS_MEANINGS = ("ok", "wedge_locked", "failed")


def status_attrs(with_failed: bool = False) -> dict:
    """CF flag attributes for a ``status`` variable."""
    meanings = STATUS_MEANINGS if with_failed else STATUS_MEANINGS[:2]
    return {
        "flag_values": list(range(len(meanings))),
        "flag_meanings": " ".join(meanings),
    }


def annotate(ds, with_failed: bool = False):
    """Set ``units``, ``long_name`` and (where declared) ``description`` on every declared
    variable and coordinate of ``ds``."""
    for name in list(ds.variables):
        if name in VARIABLES:
            units, long_name = VARIABLES[name]
            if units:
                ds[name].attrs["units"] = units
            ds[name].attrs["long_name"] = long_name
            if name in DESCRIPTIONS:
                ds[name].attrs["description"] = DESCRIPTIONS[name]
    if "status" in ds:
        ds["status"].attrs.update(status_attrs(with_failed))
    return ds
