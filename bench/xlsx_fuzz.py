"""Adversarial .xlsx r-tables: no input may cost more than 2 s or 100 MB to read or refuse.

    .venv/bin/python bench/xlsx_fuzz.py [--cases 300] [--seed 1956]
    .venv/bin/python bench/xlsx_fuzz.py --smoke     # 40 cases: seconds

Each case is a small workbook built to be expensive: a declared <dimension> of
the whole sheet, a last row at 1,048,576 (blank rows between), rows of 16,384
cells, thousands of shared strings, or a member that inflates to megabytes.
Every case must end in a result or an RTableError (nothing else); the worst
time and the worst peak of traced memory are printed, and the run fails (exit 1)
past either limit. Timed, so never in the test suite: the machines are shared.
"""

import argparse
import io
import random
import sys
import tempfile
import time
import tracemalloc
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import openpyxl  # noqa: E402
from scratch import parse  # noqa: E402

from calibration.reduction import RTableError, read_calibrator, read_rtable  # noqa: E402

SEED = ROOT / "calibration" / "demo" / "seed-plate-1A"


def base_workbook(rows) -> bytes:
    workbook = openpyxl.Workbook()
    for row in rows:
        workbook.active.append(row)
    buffer = io.BytesIO()
    workbook.save(buffer)
    return buffer.getvalue()


def rewrite(data: bytes, sheet=None, extra=()) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            content = zin.read(item.filename)
            if sheet and item.filename == "xl/worksheets/sheet1.xml":
                content = sheet(content.decode()).encode()
            zout.writestr(item, content)
        for name, content in extra:
            zout.writestr(name, content)
    return out.getvalue()


def case(rng: random.Random) -> tuple[str, bytes]:
    seed_rows = [line.split(",") for line in (SEED / "I-II.csv").read_text().split()]
    rows = [seed_rows[0]] + [[b, float(beta), float(r)] for b, beta, r in seed_rows[1:]]
    data = base_workbook(rows)
    kind = rng.choice(["dimension", "last-row", "wide-row", "shared-strings", "inflating", "gaps", "styles",
                       "tiny-strings"])
    if kind == "dimension":
        return kind, rewrite(data, lambda s: s.replace('<dimension ref="A1:C13" />', '<dimension ref="A1:XFD1048576"/>')
                             .replace('<dimension ref="A1:C13"/>', '<dimension ref="A1:XFD1048576"/>'))
    if kind == "last-row":
        r = rng.choice([10_001, 100_000, 1_048_576])
        last = f'<row r="{r}"><c r="A{r}"><v>1</v></c></row>'
        return kind, rewrite(data, lambda s: s.replace("</sheetData>", last + "</sheetData>"))
    if kind == "wide-row":
        cells = "".join(f'<c r="{_column(i)}20"><v>{i}</v></c>' for i in range(1, rng.choice([2_000, 16_384])))
        return kind, rewrite(data, lambda s: s.replace("</sheetData>", f'<row r="20">{cells}</row></sheetData>'))
    if kind == "shared-strings":
        count = rng.choice([10_000, 50_000, 200_000])
        strings = "".join(f"<si><t>{'x' * rng.randint(1, 30)}</t></si>" for _ in range(count))
        return kind, rewrite(data, extra=[("xl/sharedStrings.xml", f'<sst count="{count}">{strings}</sst>')])
    if kind == "styles":  # thousands of cell formats and fonts: parsed whole before the first row
        count = rng.choice([5_000, 20_000, 40_000])
        return kind, _styles(data, count)
    if kind == "tiny-strings":  # as many shared strings as fit in the container's cap
        count = rng.choice([50_000, 150_000])
        return kind, rewrite(data, extra=[("xl/sharedStrings.xml", f'<sst count="{count}">' + "<si><t/></si>" * count
                                           + "</sst>")])
    if kind == "inflating":
        return kind, rewrite(data, extra=[("xl/media/padding.bin", b"\0" * rng.choice([3, 50, 200]) * 1024 * 1024)])
    gaps = sorted(rng.sample(range(14, 1_000_000), 500))
    rows_xml = "".join(f'<row r="{r}"><c r="A{r}"><v>0</v></c></row>' for r in gaps)
    return kind, rewrite(data, lambda s: s.replace("</sheetData>", rows_xml + "</sheetData>"))


def _styles(data: bytes, count: int) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            content = zin.read(item.filename)
            if item.filename == "xl/styles.xml":
                xfs = '<xf numFmtId="0" fontId="0" fillId="0" borderId="0" xfId="0"/>' * count
                content = content.decode().replace('<cellXfs count="1">', f'<cellXfs count="{count + 1}">' + xfs)
                content = content.encode()
            zout.writestr(item, content)
    return out.getvalue()


def _column(index: int) -> str:
    name = ""
    while index:
        index, rest = divmod(index - 1, 26)
        name = chr(65 + rest) + name
    return name


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=300)
    parser.add_argument("--seed", type=int, default=1956)
    args = parse(parser, cases=40)
    rng = random.Random(args.seed)
    calibrator = read_calibrator(SEED / "calibrator.csv")
    worst = {}
    path = Path(tempfile.mkdtemp(prefix="xlsx-fuzz-")) / "fuzz.xlsx"  # read from a file, as a path upload is
    for _ in range(args.cases):
        kind, data = case(rng)
        path.write_bytes(data)
        tracemalloc.start()
        start = time.perf_counter()
        try:
            read_rtable(path, calibrator)
            outcome = "read"
        except RTableError:
            outcome = "refused"
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        seconds, megabytes, size, _ = worst.get(kind, (0.0, 0.0, 0, ""))
        worst[kind] = (max(seconds, elapsed), max(megabytes, peak / 1e6), max(size, len(data)), outcome)
    for kind, (seconds, megabytes, size, outcome) in sorted(worst.items()):
        print(f"{kind:<15} worst {seconds * 1000:7.1f} ms, peak {megabytes:6.1f} MB, "
              f"files up to {size / 1024:6.1f} KiB (last: {outcome})")
    slowest = max(w[0] for w in worst.values())
    largest = max(w[1] for w in worst.values())
    path.unlink()
    path.parent.rmdir()
    within = slowest < 2 and largest < 100
    print(f"all {args.cases} cases: worst {slowest:.2f} s, {largest:.1f} MB (limits 2 s, 100 MB): "
          + ("within" if within else "EXCEEDED"))
    if not within:
        sys.exit(1)


if __name__ == "__main__":
    main()
