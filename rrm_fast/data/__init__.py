"""Data files shipped with rrm_fast (see README.md in this folder for their sources)."""

from __future__ import annotations

import csv
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent
KANE2021_TABLE = DATA_DIR / "kane2021_table2.csv"


def kane2021_table() -> dict[str, dict]:
    """Tables 1-2 of Kane, Riahi and Do (Coatings 2021, 11, 538), by surface.

    Returns
    -------
    dict
        surface name -> ``{"description": str, "mpd": MPD [m], "crr_rrm": the paper's
        model Crr [1], "crr_ws": the Wehner/Schulze measurement [1]}``, in table order.
    """
    with open(KANE2021_TABLE, newline="") as fh:
        return {r["surface"]: {"description": r["description"],
                               "mpd": float(r["mpd_mm"]) * 1e-3,
                               "crr_rrm": float(r["crr_rrm"]), "crr_ws": float(r["crr_ws"])}
                for r in csv.DictReader(fh)}
