"""Units, long names and flags of every output variable, declared once.

:func:`annotate` copies these declarations onto a Dataset; ``rrm_fast.simulate`` and the
sweep's NetCDF writer both use it, so a variable reads the same wherever it appears.
Units are UDUNITS strings.
"""

from __future__ import annotations

from .params import PARAMETERS

# name: (units, long_name)
VARIABLES: dict[str, tuple[str, str]] = {
    "crr": ("1", "rolling resistance coefficient, mean of Crr_n over the averaging steps (Eq. 4)"),
    "crr_std": ("1", "population standard deviation of Crr_n over the averaging steps"),
    "crr_sem": ("1", "standard error of the mean Crr, batch means over blocks of sem_block steps"),
    "crr_dissipation": ("1", "dissipated energy per distance rolled / W (energy audit of Eq. 4)"),
    "dissipation_t": ("J", "energy dissipated in each step (dampers and released states)"),
    "energy_t": ("J", "elastic energy stored in the window after each step"),
    "locked_steps": ("1", "wedge-locked element-steps in the averaging range (1 - mu s <= 0)"),
    "status": ("1", "cell status"),
    "crr_moment": ("1", "rolling resistance of the asymmetric pressure about the axle, sum F h'(xi) / W"),
    "contact_fraction": ("1", "mean fraction of rubber slots in contact"),
    "delta_mean": ("m", "mean vertical position of the tire, delta"),
    "crr_t": ("1", "rolling resistance coefficient at each step, Crr_n (NaN where wedge-locked)"),
    "delta_t": ("m", "vertical position of the tire at each step, delta_n"),
    "load_t": ("N", "sum of the element normal forces F_k at each step"),
    "x": ("m", "tire-centre position along the profile, c_n dx"),
    "half_slots": ("1", "half window k_a: slots k = -k_a..k_a"),
    "n_avg": ("1", "number of averaging steps"),
    "n_warm": ("1", "number of warm-up steps discarded"),
    "sem_block": ("1", "block length of the batch means behind crr_sem [steps]"),
    "profile": ("", "road profile name"),
    "profile_set": ("", "set of road profiles the profile belongs to"),
    "mpd": ("m", "mean profile depth (ISO 13473-1)"),
    "etd": ("m", "estimated texture depth, 0.2 mm + 0.8 MPD"),
    "rsk": ("1", "profile skewness Rsk"),
    "rms_slope": ("1", "root-mean-square profile slope"),
    "dx": ("m", "profile spacing"),
    "length": ("m", "profile length"),
    "sha256": ("", "SHA-256 checksum of the cleaned profile heights and spacing"),
    "z": ("m", "cleaned road profile heights (NaN-padded)"),
    "n_samples": ("1", "number of samples of the profile"),
    "mpd_spacing": ("m", "ISO 13473-1 resampling interval the MPD was computed at (0.5 or 1 "
                         "mm from the data, or the profile entry's spacing)"),
    "cleaning_touched": ("1", "samples each cleaning step touched (dropouts filled, spikes, ...)"),
    "cleaning_step": ("", "cleaning step of the profile reader (rrm_fast.profiles.CLEANING_STEPS)"),
    "texture_note": ("", "why a profile's texture measures are undefined (empty when defined)"),
    "error": ("", "error of a failed cell, 'Class: message' (empty when it ran)"),
    "warning": ("", "first warning of a cell (coarse window, implausible input or Crr, ...)"),
    "error_type": ("", "exception class of a failed cell (empty when it ran)"),
    # the areal (3-D) model (rrm_fast.areal) and areal sweeps
    "crr_row": ("1", "each tread row's share of Crr, Eq. 4 summed over the row's elements "
                     "(sums over rows to crr)"),
    "load_row": ("N", "mean normal load carried by each tread row (sums over rows to W)"),
    "row": ("1", "tread row index, across the tread"),
    "y": ("m", "row centre across the tread, from the tire's mid-plane"),
    "n_rows": ("1", "number of tread rows (1 for a line)"),
    "row_width": ("m", "width of one tread row, width / n_rows"),
    "dy": ("m", "row spacing of an areal strip across travel (NaN for a line)"),
    # self-heating sweeps (rubber.self_heating; rrm_fast.heating, MODEL.md "Self-heating")
    "tread_temperature": ("K", "steady tread temperature T where the dissipated power "
                               "equals h_c (T - T_ambient)"),
    "self_heating_power": ("W", "power dissipated in the tread at that temperature, "
                                "crr_dissipation W V"),
    "self_heating_residual": ("K", "miss of the heat balance, T - T_ambient - P / h_c"),
    "self_heating_iterations": ("1", "simulations the heat balance ran"),
    "self_heating_converged": ("1", "1 if the heat balance met its tolerance, 0 if not"),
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
    """Set ``units`` and ``long_name`` on every declared variable and coordinate of ``ds``."""
    for name in list(ds.variables):
        if name in VARIABLES:
            units, long_name = VARIABLES[name]
            if units:
                ds[name].attrs["units"] = units
            ds[name].attrs["long_name"] = long_name
    if "status" in ds:
        ds["status"].attrs.update(status_attrs(with_failed))
    return ds
