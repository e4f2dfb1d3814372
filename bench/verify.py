"""Benchmark of the public verify page against what an outsider uploads (issue #29, 1).

    .venv/bin/python bench/verify.py [--repeat 5] [--depths 16,18,24,30]
    .venv/bin/python bench/verify.py --smoke     # 1 repeat, depth 16: seconds

A scratch SQLite database with the demo lab (its issued certificate signed by a demo CA of the bench's
own); then, anonymously through Django's test client, the median wall time and the server's own CPU
time (this process and its children) of one POST to /verify/ with: the issued PDF, its DCC, and PDFs
signed by a self-made key whose catalogue fans out 2^N ways to an object changed after the signature
(tests/reports/hostile_files.py); each verdict must be the expected one. Then an r-table workbook read
as an upload is (its parse in the confined child, common/confined.py) and one with 2 MB of shared
strings renamed xl/strs.xml, which must be refused by its part cap (issue #29, 7). Run by hand, never by
the test suite.
"""

import argparse
import os
import resource
import statistics
import time

from scratch import ROOT, default_url, demo_signer, parse, scratch_django


def cpu_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--depths", default="16,18,24,30")
    options = parse(parser, repeat=1, depths="16")
    demo_signer()
    os.environ["VERIFY_UPLOADS_PER_MINUTE"] = "100000"
    scratch_django(default_url("verify.sqlite3"))
    from django.core.files.uploadedfile import SimpleUploadedFile
    from django.core.management import call_command
    from django.test import Client

    from reports.models import Certificate
    from tests.reports.hostile_files import nested_object_pdf

    call_command("load_demo", verbosity=0)
    issued = Certificate.objects.get()
    files = {"the issued PDF": (issued.pdf, "Genuine."), "its DCC": (issued.dcc, "Genuine.")}
    for depth in (int(d) for d in options.depths.split(",")):
        files[f"2^{depth} paths ({len(nested_object_pdf(depth))} B)"] = (nested_object_pdf(depth), "Not genuine")
    client = Client()
    print(f"{'file':<28} {'wall (median)':>14} {'CPU (median)':>13}  verdict")
    for name, (data, expected) in files.items():
        walls, cpus = [], []
        for _ in range(options.repeat):
            wall, cpu = time.perf_counter(), cpu_seconds()
            page = client.post("/verify/", {"pdf": SimpleUploadedFile("file", data)}).content.decode()
            walls.append(time.perf_counter() - wall)
            cpus.append(cpu_seconds() - cpu)
            assert expected in page, (name, page[page.find('id="verdict"'):][:400])
        print(f"{name:<28} {statistics.median(walls):>12.2f} s {statistics.median(cpus):>11.2f} s  {expected}")
    workbooks(options.repeat)


def workbooks(repeat: int) -> None:
    import csv
    import io
    import zipfile

    import openpyxl

    from calibration.reduction import RTableError, read_calibrator, read_rtable

    seed = ROOT / "calibration" / "demo" / "seed-plate-1A"
    calibrator = read_calibrator(seed / "calibrator.csv")
    book = openpyxl.Workbook()
    for row in csv.reader(io.StringIO((seed / "I-II.csv").read_text())):
        book.active.append([row[0], *map(float, row[1:])] if row[0] in ("I", "II") else row)
    buffer = io.BytesIO()
    book.save(buffer)
    good = buffer.getvalue()
    hostile = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(good)) as source, zipfile.ZipFile(hostile, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            out.writestr(item, source.read(item))
        out.writestr("xl/strs.xml", b'<sst xmlns="http://schemas.openxmlformats.org/spreadsheetml/2006/main">'
                     + b"<si><t>x</t></si>" * (2 * 2**20 // 17) + b"</sst>")
    print(f"{'workbook':<28} {'wall (median)':>14} {'CPU (median)':>13}  verdict")
    for name, data in (("seed I-II.xlsx", good), (f"strs.xml ({len(hostile.getvalue())} B)", hostile.getvalue())):
        walls, cpus, verdict = [], [], ""
        for _ in range(repeat):
            wall, cpu = time.perf_counter(), cpu_seconds()
            try:
                read_rtable(data, calibrator, name="I-II.xlsx")
                verdict = "read"
            except RTableError as refused:
                verdict = f"refused: {str(refused)[:60]}"
            walls.append(time.perf_counter() - wall)
            cpus.append(cpu_seconds() - cpu)
        print(f"{name:<28} {statistics.median(walls):>12.2f} s {statistics.median(cpus):>11.2f} s  {verdict}")
        assert (verdict == "read") if data is good else (verdict.startswith("refused: ") and "strs.xml" in verdict)


if __name__ == "__main__":
    main()
