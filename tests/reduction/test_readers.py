"""The readers accept every layout METHOD.md and the issue name, and read them alike."""

import io
import re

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


@pytest.mark.parametrize(("rows", "where"), [
    ([["bank", "beta_deg", "r_mm"], ["I", 45.0, "=1+1"]], "formula.xlsx:2: cell C2 holds a formula"),
    ([["bank", "beta_deg", "r_mm"], ["I", 45.0, 152.368], ["I", 37.5, "=238.0019+100"]],
     "formula.xlsx:3: cell C3 holds a formula"),
    ([["bank", "beta_deg", "r_mm"], ["I", 45.0, '=HYPERLINK("http://example.org","152.368")']],
     "formula.xlsx:2: cell C2 holds a formula"),
])
def test_xlsx_cells_with_formulas_are_refused(seed_calibrator, rows, where):
    """The lab reduces the values a file states; a formula (its cached value unchecked, or a live link) is
    refused at its cell, not read for its cached value and kept."""
    with pytest.raises(RTableError, match=re.escape(where) + ".*save the r-table with values only"):
        read_rtable(xlsx_bytes(rows), seed_calibrator, name="formula.xlsx")


def test_a_formula_in_another_sheet_is_refused_too(seed_calibrator, seed_dir):
    workbook = openpyxl.Workbook()
    for row in csv_rows(seed_dir / "I-II.csv"):
        workbook.active.append(row)
    workbook.create_sheet("notes")["A1"] = '=HYPERLINK("http://example.org","see")'
    buffer = io.BytesIO()
    workbook.save(buffer)
    with pytest.raises(RTableError, match=r"formula.xlsx:1: cell A1 of sheet2.xml holds a formula"):
        read_rtable(buffer.getvalue(), seed_calibrator, name="formula.xlsx")


@pytest.mark.parametrize("bank", ["$\\X^$", "I II", "ＩＩ", "I\u200b", "A" * 11, "I-II", "<b>"])
def test_bank_names_are_letters_and_digits_only(tmp_path, bank):
    path = tmp_path / "calibrator.csv"
    path.write_text(f"bank,azimuth_deg,beta_nominal_deg,beta_deg\n{bank},135,7.5,7.5\n", encoding="utf-8")
    with pytest.raises(CalibratorError, match=r"calibrator.csv:2: bank .* is not a bank name: letters A-Z and digits"):
        read_calibrator(path)


def xlsx_with_dimension(rows, dimension="A1:XFD1048576", last_row=None) -> bytes:
    """A workbook whose sheet declares ``dimension``, optionally with one more cell at ``last_row``."""
    import zipfile

    good = xlsx_bytes(rows)
    source, target = io.BytesIO(good), io.BytesIO()
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.startswith("xl/worksheets/sheet"):
                text = data.decode()
                text = re.sub(r'<dimension ref="[^"]*" */>', f'<dimension ref="{dimension}"/>', text)
                if last_row:
                    text = text.replace("</sheetData>", f'<row r="{last_row}"><c r="A{last_row}" t="n"><v>1</v></c>'
                                                        "</row></sheetData>")
                data = text.encode()
            zout.writestr(item, data)
    return target.getvalue()


def test_a_declared_dimension_of_the_whole_sheet_costs_nothing(tmp_path, seed_dir, seed_calibrator):
    rows = csv_rows(seed_dir / "I-II.csv")
    path = tmp_path / "wide.xlsx"
    path.write_bytes(xlsx_with_dimension(rows))
    assert b'ref="A1:XFD1048576"' in zipfile_member(path.read_bytes(), "xl/worksheets/sheet1.xml")
    table = read_rtable(path, seed_calibrator)  # read as the rows are, not padded to 16,384 columns
    from_csv = read_rtable(seed_dir / "I-II.csv", seed_calibrator)
    assert (table.r_first_mm, table.r_second_mm) == (from_csv.r_first_mm, from_csv.r_second_mm)


def test_blank_rows_count_toward_the_row_limit(tmp_path, seed_calibrator):
    path = tmp_path / "tall.xlsx"
    path.write_bytes(xlsx_with_dimension([["bank", "beta_deg", "r_mm"], ["I", 45.0, 152.368]], last_row=1_048_576))
    with pytest.raises(RTableError, match=r"tall.xlsx:10001: more than 10000 rows, blank ones included"):
        read_rtable(path, seed_calibrator)


def test_a_workbook_that_unpacks_to_megabytes_is_refused_before_it_is_parsed(tmp_path, seed_calibrator):
    import zipfile

    target = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(xlsx_bytes([["bank", "beta_deg", "r_mm"]]))) as zin, \
            zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        for n in range(12):  # each part within its own cap, together past the workbook's
            zout.writestr(f"xl/media/padding{n}.bin", b"\0" * 250 * 1024)
    path = tmp_path / "strings.xlsx"
    path.write_bytes(target.getvalue())
    assert path.stat().st_size < 100_000
    with pytest.raises(RTableError, match=r"strings.xlsx:1: the workbook unpacks to \d+ KiB, more than 2048 KiB"):
        read_rtable(path, seed_calibrator)


@pytest.mark.parametrize("part, content", [
    ("xl/sharedStrings.xml", "<sst>" + "<si><t>x</t></si>" * 40_000 + "</sst>"),
    ("xl/styles.xml", None),  # 20,000 cell formats: parsed whole by openpyxl before the first row
])
def test_the_parts_openpyxl_parses_whole_are_capped_each(tmp_path, seed_calibrator, part, content):
    """An 8 KiB workbook whose styles took 5 s to parse on a server (issue #23): refused at the container."""
    import zipfile

    target = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(xlsx_bytes([["bank", "beta_deg", "r_mm"]]))) as zin, \
            zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "xl/styles.xml" and content is None:
                xfs = '<xf numFmtId="0" fontId="0" fillId="0" borderId="0" xfId="0"/>' * 20_000
                data = data.decode().replace('<cellXfs count="1">', '<cellXfs count="20001">' + xfs).encode()
            if item.filename != part or content is None:
                zout.writestr(item, data)
        if content is not None:
            zout.writestr(part, content)
    path = tmp_path / "parts.xlsx"
    path.write_bytes(target.getvalue())
    assert path.stat().st_size < 20_000
    name = part.rsplit("/", 1)[-1]
    with pytest.raises(RTableError, match=rf"parts.xlsx:1: the workbook's {name} unpacks to \d+ KiB, more than 256"):
        read_rtable(path, seed_calibrator)


def zipfile_member(data: bytes, member: str) -> bytes:
    import zipfile

    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return archive.read(member)


def rewritten(good: bytes, change) -> bytes:
    """The workbook ``good`` with each part passed through ``change(name, data)``, which returns the
    (name, data) pairs to write in its place."""
    import zipfile

    target = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(good)) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            for name, data in change(item.filename, zin.read(item.filename)):
                zout.writestr(name, data)
    return target.getvalue()


def test_shared_strings_under_another_name_are_capped_too(seed_calibrator):
    """openpyxl finds the shared strings by the workbook's relationships: 2 MB of them in xl/strs.xml,
    declared by content type and relationship, once passed a cap that went by name (issue #29, 7)."""
    strings = ("<sst xmlns=\"http://schemas.openxmlformats.org/spreadsheetml/2006/main\">"
               + "<si><t>bank</t></si><si><t>beta_deg</t></si><si><t>r_mm</t></si>"
               + "<si><t>x</t></si>" * 100_000 + "</sst>").encode()
    declared = {  # what openpyxl follows to find them
        "[Content_Types].xml": (b"</Types>", b'<Override PartName="/xl/strs.xml" ContentType="application/'
                                             b'vnd.openxmlformats-officedocument.spreadsheetml.sharedStrings+xml"/>'),
        "xl/_rels/workbook.xml.rels": (b"</Relationships>", b'<Relationship Id="rIdStrings" Type="http://schemas.'
                                       b'openxmlformats.org/officeDocument/2006/relationships/sharedStrings" '
                                       b'Target="strs.xml"/>')}

    def rename(name, data):
        if name in declared:
            end, declaration = declared[name]
            data = data.replace(end, declaration + end)
        if name == "[Content_Types].xml":
            return [(name, data), ("xl/strs.xml", strings)]
        return [(name, data)]

    renamed = rewritten(xlsx_bytes([["bank", "beta_deg", "r_mm"]]), rename)
    assert 1_000_000 < len(strings) < 2_000_000 and len(renamed) < 40_000  # within the workbook's whole cap
    with pytest.raises(RTableError, match=r"strs.xlsx:1: the workbook's strs.xml unpacks to \d+ KiB, more than 256"):
        read_rtable(renamed, seed_calibrator, name="strs.xlsx")


@pytest.mark.parametrize(("cell", "where"), [
    ("<c r='C2'><f>1+1</f><v>2</v></c>", "formula.xlsx:2: cell C2 holds a formula"),
    ("<c><f>1+1</f><v>2</v></c>", "formula.xlsx:1: a cell holds a formula"),
    ('<c r="C2"><x:f xmlns:x="http://schemas.openxmlformats.org/spreadsheetml/2006/main">1+1</x:f><v>2</v></c>',
     "formula.xlsx:2: cell C2 holds a formula"),
])
def test_a_formula_however_its_cell_is_written_is_refused(seed_calibrator, cell, where):
    def plant(name, data):
        if name == "xl/worksheets/sheet1.xml":
            data = data.replace(b"</sheetData>", b'<row r="2">' + cell.encode() + b"</row></sheetData>")
        return [(name, data)]

    planted = rewritten(xlsx_bytes([["bank", "beta_deg", "r_mm"]]), plant)
    with pytest.raises(RTableError, match=re.escape(where) + ".*save the r-table with values only"):
        read_rtable(planted, seed_calibrator, name="formula.xlsx")


def test_a_formula_in_a_worksheet_under_another_name_is_refused(seed_calibrator):
    def rename(name, data):
        if name == "xl/worksheets/sheet1.xml":
            data = data.replace(b"</sheetData>", b'<row r="2"><c r="C2"><f>1+1</f><v>2</v></c></row></sheetData>')
            return [("xl/data.bin", data)]
        return [(name, data.replace(b"worksheets/sheet1.xml", b"data.bin"))]

    renamed = rewritten(xlsx_bytes([["bank", "beta_deg", "r_mm"]]), rename)
    with pytest.raises(RTableError, match=r"formula.xlsx:2: cell C2 of data.bin holds a formula"):
        read_rtable(renamed, seed_calibrator, name="formula.xlsx")
