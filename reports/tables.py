"""The USGS layout of distortion: each semi-diagonal referred to the plate's CFL."""


def semi_diagonal_distortion(result: dict) -> dict:
    """Distortion referred to the plate's CFL along each semi-diagonal (bank).

    An image's distortion referred to the CFL is its distortion compensated
    for tipping (Table 8 column 3) plus ``(EFL_d - CFL) t``, with the EFL and
    mean tangent t of its diameter.

    Returns ``{"banks": [...], "rows": [{"beta_deg", "values": [...], "average"}],
    "largest_departure_mm"}``, rows by ascending angle, values in bank order.
    """
    cfl = result["cfl_mm"]
    banks, by_bank = [], {}
    for diameter in result["diameters"]:
        shift = diameter["efl_mm"] - cfl
        for row in diameter["table8"]:
            if row["bank"] not in by_bank:
                banks.append(row["bank"])
                by_bank[row["bank"]] = {}
            by_bank[row["bank"]][row["beta_deg"]] = row["compensated_mm"] + shift * row["t"]
    angles = sorted(set.intersection(*(set(v) for v in by_bank.values())))
    rows, largest = [], 0.0
    for beta in angles:
        values = [by_bank[bank][beta] for bank in banks]
        average = sum(values) / len(values)
        largest = max(largest, *(abs(v - average) for v in values))
        rows.append({"beta_deg": beta, "values": values, "average": average})
    return {"banks": banks, "rows": rows, "largest_departure_mm": largest}

