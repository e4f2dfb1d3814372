"""The readers accept every layout METHOD.md and the issue name, and read them alike."""

import io

import openpyxl
import pytest

from calibration.reduction import CalibratorError, RTableError, read_calibrator, read_rtable, reduce_plate


def test_seed_calibrator_pairs_opposite_banks_into_diameters(seed_calibrator):
    assert seed_calibrator.diameters == (("I", "II"), ("III", "IV"))
    assert [b.azimuth_deg for b in seed_calibrator.banks] == [135, 315, 225, 45]
    assert seed_calibrator.bank("IV").calibrated_angle_deg(45.0) == 45.028474


def test_long_layout_is_read_with_the_first_side_first(seed_dir, seed_calibrator):
    table = read_rtable(seed_dir / "I-II.csv", seed_calibrator)
    assert table.banks == ("I", "II")
    assert table.beta_nominal_deg == (7.5, 15.0, 22.5, 30.0, 37.5, 45.0)
    assert table.r_first_mm[-1] == 152.368 and table.lines_first[-1] == 2
    assert table.r_second_mm[-1] == 153.690 and table.lines_second[-1] == 13


def wide_text(seed_dir, name="I-II.csv"):
    rows = [line.split(",") for line in (seed_dir / name).read_text().split()[1:]]
    banks = list(dict.fromkeys(bank for bank, _, _ in rows))
    by = {(bank, beta): r for bank, beta, r in rows}
    angles = sorted({beta for _, beta, _ in rows}, key=float, reverse=True)
    lines = [f"beta_deg,{banks[0]},{banks[1]}"] + [f"{b},{by[banks[0], b]},{by[banks[1], b]}" for b in angles]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("variant", ["wide", "semicolon", "bom", "crlf", "reordered", "second-bank-first"])
def test_csv_variants_read_like_the_seed(seed_dir, seed_calibrator, variant):
    text = (seed_dir / "I-II.csv").read_text()
    if variant == "wide":
        text = wide_text(seed_dir)
    elif variant == "semicolon":
        text = text.replace(",", ";").replace(".", ",")
    elif variant == "bom":
        text = "\ufeff" + text
    elif variant == "crlf":
        text = text.replace("\n", "\r\n")
    elif variant == "reordered":
        text = "r_mm,bank,beta_deg\n" + "".join(
            f"{r},{bank},{beta}\n" for bank, beta, r in (line.split(",") for line in text.split()[1:])
        )
    elif variant == "second-bank-first":
        header, *rows = text.split()
        text = "\n".join([header, *reversed(rows)]) + "\n"
    table = read_rtable(text.encode(), seed_calibrator, name="variant.csv")
    seed = read_rtable(seed_dir / "I-II.csv", seed_calibrator)
    assert table.banks == seed.banks
    assert table.beta_nominal_deg == seed.beta_nominal_deg
    assert table.r_first_mm == seed.r_first_mm
    assert table.r_second_mm == seed.r_second_mm


def xlsx_bytes(rows, start_row=1) -> bytes:
    workbook = openpyxl.Workbook()
    sheet = workbook.active
    for i, row in enumerate(rows):
        for j, value in enumerate(row):
            sheet.cell(row=start_row + i, column=j + 1, value=value)
    workbook.create_sheet("ignored").append(["not", "read"])
    buffer = io.BytesIO()
    workbook.save(buffer)
    return buffer.getvalue()


def csv_rows(path):
    rows = [line.split(",") for line in path.read_text().split()]
    return [rows[0]] + [[bank, float(beta), float(r)] for bank, beta, r in rows[1:]]


def test_xlsx_long_and_wide_layouts_reduce_like_the_csv(seed_dir, seed_calibrator, seed_rtables):
    long = read_rtable(xlsx_bytes(csv_rows(seed_dir / "I-II.csv")), seed_calibrator, name="I-II.xlsx")
    wide_rows = [line.split(",") for line in wide_text(seed_dir, "III-IV.csv").split()]
    wide_rows = [wide_rows[0]] + [[float(x) for x in row] for row in wide_rows[1:]]
    wide = read_rtable(xlsx_bytes(wide_rows, start_row=3), seed_calibrator, name="III-IV.xlsx")
    assert wide.header_line == 3
    from_xlsx = reduce_plate(seed_calibrator, [long, wide]).to_dict()
    from_csv = reduce_plate(seed_calibrator, seed_rtables).to_dict()
    assert from_xlsx["cfl_mm"] == from_csv["cfl_mm"]
    assert from_xlsx["tipping"] == from_csv["tipping"]


def test_xlsx_numbers_stored_as_text_are_read(seed_dir, seed_calibrator):
    rows = [line.split(",") for line in (seed_dir / "I-II.csv").read_text().split()]
    table = read_rtable(xlsx_bytes(rows), seed_calibrator, name="text.xlsx")
    assert table.r_second_mm[-1] == 153.690


def test_xlsx_calibrator_is_read(seed_dir):
    rows = [line.split(",") for line in (seed_dir / "calibrator.csv").read_text().split()]
    rows = [rows[0]] + [[bank, float(a), float(n), float(b)] for bank, a, n, b in rows[1:]]
    calibrator = read_calibrator(xlsx_bytes(rows), name="calibrator.xlsx")
    assert calibrator == read_calibrator(seed_dir / "calibrator.csv", name="calibrator.xlsx")


def test_a_corrupt_xlsx_is_an_error_of_its_own(seed_calibrator):
    data = xlsx_bytes([["bank", "beta_deg", "r_mm"]])[:300]
    with pytest.raises(CalibratorError, match=r"not a readable \.xlsx workbook"):
        read_calibrator(data, name="broken.xlsx")


def test_an_xlsx_with_an_entity_bomb_is_refused_not_expanded(seed_calibrator):
    import zipfile

    good = xlsx_bytes([["bank", "beta_deg", "r_mm"], ["I", 45.0, 152.368]])
    bomb = ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
            + "".join(f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10 if i else "&lol;" * 10}">'
                      for i in range(9))
            + ']><worksheet xmlns="http://schemas.openxmlformats.org/spreadsheetml/2006/main"><sheetData>'
              '<row r="1"><c r="A1" t="inlineStr"><is><t>&lol8;</t></is></c></row></sheetData></worksheet>')
    source, target = io.BytesIO(good), io.BytesIO()
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = bomb.encode() if item.filename == "xl/worksheets/sheet1.xml" else zin.read(item.filename)
            zout.writestr(item, data)
    with pytest.raises(RTableError, match=r"bomb.xlsx:1: not a readable \.xlsx workbook"):
        read_rtable(target.getvalue(), seed_calibrator, name="bomb.xlsx")


def test_xlsx_formulas_are_not_evaluated(seed_calibrator):
    """Only the values a spreadsheet saved are read; a formula nobody computed reads as empty."""
    rows = [["bank", "beta_deg", "r_mm"], ["I", 45.0, "=1+1"]]
    with pytest.raises(RTableError, match=r"formula.xlsx:2: expected 3 values \(bank,beta_deg,r_mm\), got 2"):
        read_rtable(xlsx_bytes(rows), seed_calibrator, name="formula.xlsx")
