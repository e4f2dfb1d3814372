"""What an upload finds is said at once (#31, 5): the flash after an upload whose banks look swapped, or whose
file is byte for byte another file of the calibration, is an amber warning that names the finding, not a green
"Stored"; the plate page says it above its upload box, before anything else."""

from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from calibration.models import Plate, RTable
from common import once
from tests.factories import SEED, SEED_2B


def post_upload(client, plate, files):
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced", once.FIELD: once.new_token(), "files": [
        SimpleUploadedFile(name, content, "text/csv") for name, content in files]}
    return client.post(reverse("calibration:plate-upload", args=[plate.pk]), form, follow=True)


def messages_of(response) -> list[tuple[str, str]]:
    return [(m.level_tag, str(m)) for m in response.context["messages"]]


def swapped_at_30() -> bytes:
    rows = (SEED / "I-II.csv").read_text().splitlines()
    at = {bank: next(i for i, row in enumerate(rows) if row.startswith(f"{bank},30,")) for bank in ("I", "II")}
    first, second = (rows[at[bank]].rsplit(",", 1)[1] for bank in ("I", "II"))
    rows[at["I"]], rows[at["II"]] = f"I,30,{second}", f"II,30,{first}"
    return ("\n".join(rows) + "\n").encode()


def test_an_upload_with_swapped_banks_is_flashed_in_amber_and_named_above_the_upload_box(client, plate,
                                                                                          technician):
    client.force_login(technician)
    response = post_upload(client, plate, [("I-II.csv", swapped_at_30()),
                                           ("III-IV.csv", (SEED / "III-IV.csv").read_bytes())])
    assert messages_of(response) == [("warning", "Stored 2 r-tables and reduced the plate. Check before going on: "
                                      "banks I and II look swapped in I-II.csv at 30°.")]
    html = response.content.decode()
    assert 'class="warning"' in html  # the flash's own class: amber
    findings = html.index('id="findings"')
    assert findings < html.index('id="upload-form"') < html.index('id="swapped-I-II"')
    assert "Banks I and II look swapped in I-II.csv at 30°." in html[findings:html.index("</div>", findings)]
    assert RTable.objects.filter(plate=plate).count() == 2  # stored as received all the same


def test_a_file_that_is_another_plates_is_named_with_its_digest_at_upload_and_on_the_page(client, plate,
                                                                                          technician):
    client.force_login(technician)
    seed = [(name, (SEED / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]
    clean = post_upload(client, plate, seed)
    assert messages_of(clean) == [("success", "Stored 2 r-tables and reduced the plate.")]
    assert 'id="findings"' not in clean.content.decode()
    other = Plate.objects.create(calibration=plate.calibration, label="2B", orientation_deg=180.0)
    response = post_upload(client, other, [seed[0], ("III-IV.csv", (SEED_2B / "III-IV.csv").read_bytes())])
    sha = RTable.objects.get(plate=plate, diameter="I-II").sha256
    expected = f"I-II.csv (I-II) is plate 1A's I-II, I-II.csv (the same SHA-256 {sha[:12]}…)"
    (level, text), = messages_of(response)
    assert level == "warning" and expected in text
    assert expected in response.content.decode().replace("&#x27;", "'")
    assert "copied into this revision" not in response.content.decode()  # received twice, not a revision's copy
    # plate 1A's page names it too: its own file is plate 2B's
    page = client.get(plate.get_absolute_url()).content.decode().replace("&#x27;", "'")
    assert f"I-II.csv (I-II) is plate 2B's I-II, I-II.csv (the same SHA-256 {sha[:12]}…)" in page
