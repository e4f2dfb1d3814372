"""The lab's files in an S3-compatible bucket (``STORAGE=s3``), against an S3 server over HTTP on 127.0.0.1
(moto's server mode, tests/s3.py). What the lab writes is read back with boto3 directly, and what a test
changes in the bucket it changes with boto3, never through the code under test."""

import hashlib
import json
import os
import subprocess
import sys
import urllib.error
import urllib.request
from io import StringIO
from pathlib import Path

import pytest
from django.core.files.storage import storages
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.urls import reverse

from audit.models import AuditEvent
from calibration.models import RTable
from common import storage
from equipment.models import CalibratorConfiguration
from reports.models import Certificate
from tests.factories import once


def upload(name: str, content: bytes):
    return SimpleUploadedFile(name, content, "text/csv")


def stored_locally(media_root) -> list[Path]:
    return [path for path in Path(media_root).rglob("*") if path.is_file()] if Path(media_root).exists() else []


def test_an_uploaded_rtable_is_stored_in_the_bucket_byte_for_byte(bucket, plate, technician, client, seed_dir,
                                                                   media_root):
    received = (seed_dir / "I-II.csv").read_bytes()
    client.force_login(technician)
    response = client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload("I-II.csv", received), upload("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
        "fit_min_deg": "20", "cfl_criterion": "balanced", **once()})
    assert response.status_code == 302
    rtable = RTable.objects.get(plate=plate, file_name="I-II.csv")
    assert rtable.stored_as == f"rtables/{rtable.sha256[:2]}/{hashlib.sha256(received).hexdigest()}.csv"
    assert bucket.file(rtable.stored_as) == received  # the object, read with boto3
    configuration = CalibratorConfiguration.objects.get()
    assert bucket.file(configuration.stored_as) == (seed_dir / "calibrator.csv").read_bytes()
    assert stored_locally(media_root) == []  # nothing kept on this server's disk
    page = client.get(reverse("calibration:plate", args=[plate.pk]))
    assert page.status_code == 200 and rtable.sha256[:12] in page.content.decode()


def test_an_issued_certificates_pdf_and_dcc_land_in_the_bucket(bucket, issued, media_root):
    pdf, dcc = bucket.file(issued.stored_as), bucket.file(issued.dcc_stored_as)
    assert pdf.startswith(b"%PDF") and hashlib.sha256(pdf).hexdigest() == issued.sha256
    assert b"<dcc:digitalCalibrationCertificate" in dcc and hashlib.sha256(dcc).hexdigest() == issued.dcc_sha256
    assert issued.stored_as.startswith("certificates/") and issued.dcc_stored_as.endswith(".dcc.xml")
    assert stored_locally(media_root) == []


def test_a_certificate_is_downloaded_through_the_apps_permission_checks_never_from_a_bucket_url(
        bucket, issued, people, customer_user, client):
    from calibration.models import Customer
    from reports.models import CustomerMembership
    from tests import factories

    url = reverse("reports:pdf", args=[issued.number])
    portal = reverse("reports:portal-pdf", args=[issued.number])
    assert client.get(url).status_code == 302 and client.get(portal).status_code == 302  # to the login page
    stranger = factories.make_user("stranger", factories.CUSTOMER)  # another customer's user
    CustomerMembership.objects.create(user=stranger, customer=Customer.objects.create(name="Another customer"))
    client.force_login(stranger)
    refused = client.get(portal)
    assert refused.status_code == 404 and not refused.content.startswith(b"%PDF")
    for user, address in ((people["signatory"], url), (customer_user, portal)):
        client.force_login(user)
        response = client.get(address)
        assert response.status_code == 200 and response["Content-Type"] == "application/pdf"
        assert response.content == bucket.file(issued.stored_as)  # the bucket's bytes, answered by the app
        assert response["X-Content-SHA256"] == issued.sha256 and "Location" not in response


def test_the_objects_are_private_no_anonymous_read(bucket, issued):
    anonymous = f"{bucket.server.endpoint}/{bucket.name}/files/{issued.stored_as}"
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(anonymous, timeout=10)
    assert refused.value.code == 403
    grants = bucket.client.get_object_acl(Bucket=bucket.name, Key=f"files/{issued.stored_as}")["Grants"]
    assert [grant["Grantee"].get("URI") for grant in grants if "URI" in grant["Grantee"]] == []
    # the same server serves an object that is public: the refusal above is the object's privacy
    bucket.client.put_object(Bucket=bucket.name, Key="public-control", Body=b"public", ACL="public-read")
    assert urllib.request.urlopen(f"{bucket.server.endpoint}/{bucket.name}/public-control", timeout=10).read() \
        == b"public"


def test_verify_storage_detects_an_object_changed_in_the_bucket(bucket, issued, people, client):
    assert call_verify() == (0, "")
    assert sorted(storage.all_names()) == [key.removeprefix("files/") for key in bucket.keys("files/")]
    assert len(storage.all_names()) == 6  # two r-tables, the calibrator file and its certificate, the PDF, the DCC
    stray = storage.name_for("rtables", hashlib.sha256(b"stray").hexdigest(), ".csv")
    bucket.put(f"files/{stray}", b"stray")  # left by a transaction that rolled back
    out = StringIO()
    call_command("verify_storage", stdout=out)
    assert out.getvalue().splitlines() == [f"unreferenced: {stray}",
                                           "The file storage is intact: 6 files, 1 unreferenced."]
    changed = bucket.file(issued.stored_as) + b"%% appended in the bucket"
    bucket.put(f"files/{issued.stored_as}", changed)
    status, err = call_verify()
    assert status == 1
    assert err.strip() == f"stored file {issued.stored_as} does not match its SHA-256 {issued.sha256}"
    downloads = AuditEvent.objects.filter(kind=AuditEvent.Kind.DOWNLOAD).count()
    client.force_login(people["signatory"])
    response = client.get(reverse("reports:pdf", args=[issued.number]))
    assert response.status_code == 503 and b"failed its integrity check" in response.content
    assert AuditEvent.objects.filter(kind=AuditEvent.Kind.DOWNLOAD).count() == downloads
    bucket.delete(f"files/{issued.dcc_stored_as}")
    status, err = call_verify()
    assert status == 1 and f"stored file {issued.dcc_stored_as} is missing" in err


def test_every_read_checks_the_bucket_itself_not_a_copy_kept_by_the_server(bucket, issued):
    certificate = Certificate.objects.get(pk=issued.pk)
    assert hashlib.sha256(bytes(certificate.pdf)).hexdigest() == issued.sha256  # read once, and then
    bucket.put(f"files/{issued.stored_as}", b"%PDF-1.7 another file")  # changed in the bucket by someone else
    with pytest.raises(storage.StoredFileDamaged, match="does not match its SHA-256"):
        _ = Certificate.objects.get(pk=issued.pk).pdf


def test_a_file_another_server_wrote_to_the_bucket_is_read_here(bucket, s3_server):
    """Another application server's storage is another client of the same bucket: what it stored is read here,
    checked."""
    from django.core.files.base import ContentFile
    from storages.backends.s3 import S3Storage

    content = b"beta,r_I,r_II\n7.5,20.0,20.0\n"
    digest = hashlib.sha256(content).hexdigest()
    name = storage.name_for("rtables", digest, ".csv")
    other_server = S3Storage(**s3_server.storages(bucket.name)["default"]["OPTIONS"])
    assert other_server.save(name, ContentFile(content)) == name
    assert storage.read(name, digest) == content == bucket.file(name)


def test_backup_and_restore_through_the_bucket(bucket, issued, people, transactional_db, table_owner):
    from calibration.models import Customer
    from tests.audit.test_backup import every_row

    before = every_row()
    out = StringIO()
    call_command("backup", stdout=out)
    (key,) = bucket.backups()
    name = key.removeprefix("backups/")
    assert out.getvalue().startswith(f"Backup written to the S3 bucket {bucket.name} at {bucket.server.endpoint} "
                                     f"as {name} (")
    manifest = json.loads(_manifest_of(bucket.get(key)))
    assert issued.stored_as in manifest["files"] and issued.dcc_stored_as in manifest["files"]
    restore_list = StringIO()
    call_command("restore", "--list", stdout=restore_list)
    assert restore_list.getvalue().split() == [name]

    # then the lab goes on, and every stored file is lost from the bucket
    Customer.objects.create(name="Added after the backup")
    for stored in bucket.keys("files/"):
        bucket.delete(stored)
    assert bucket.keys("files/") == []
    with pytest.raises(storage.StoredFileDamaged, match="missing"):
        _ = Certificate.objects.get(pk=issued.pk).pdf

    call_command("restore", name, "--older", stdout=StringIO())
    assert every_row() == before
    for stored, digest in manifest["files"].items():
        assert hashlib.sha256(bucket.file(stored)).hexdigest() == digest
    assert call_verify() == (0, "")


def test_verify_audit_finds_the_newest_backups_anchor_in_the_bucket(bucket, issued, transactional_db, table_owner):
    from audit import log as audit
    from tests.audit.test_insider import run_verify, truncate_from

    call_command("backup", stdout=StringIO())
    head = audit.head()[0]
    for name in storage.all_names("certificates"):  # the PDFs are gone too: only the backup remembers the head
        bucket.delete(f"files/{name}")
    truncate_from(head)
    status, out = run_verify()
    assert status == 1 and f"event {head} (the backup lab-" in out


def test_restore_refuses_a_backup_name_that_is_not_in_the_bucket(bucket, db):
    from django.core.management.base import CommandError

    with pytest.raises(CommandError, match=f"lab-nothing.tar.gz: no such file, nor a backup of that name in the "
                                           f"S3 bucket {bucket.name}"):
        call_command("restore", "lab-nothing.tar.gz")
    with pytest.raises(CommandError, match="no such file"):
        call_command("restore", "../files/lab.tar.gz")


# --- names that are not the lab's ---------------------------------------------------------------------------

BAD_NAMES = ["../certificates/ab/" + "ab" * 32 + ".pdf", "/etc/passwd", "rtables/ab/../../x",
             "rtables/ab/" + "cd" * 32 + ".csv", "rtables//ab" + "ab" * 32, "rtables/ab/" + "ab" * 32 + ".csv/..",
             "RTABLES/ab/" + "ab" * 32 + ".csv", ""]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_a_name_with_dots_an_absolute_path_or_of_another_shape_is_refused_before_the_bucket(bucket, db, name):
    before = bucket.keys()
    with pytest.raises(ValueError, match="is not a stored file's name"):
        storage.put(name, b"x", hashlib.sha256(b"x").hexdigest())
    with pytest.raises(storage.StoredFileDamaged, match="is not a stored file's name"):
        storage.read(name, hashlib.sha256(b"x").hexdigest())
    assert bucket.keys() == before


def test_a_row_edited_to_name_another_object_by_dots_is_a_damaged_file_never_served(bucket, issued, people, client):
    """A name that climbs to another object whose SHA-256 the row also carries: the bucket would normalise it to
    that object (and its digest would match), so the name's shape alone refuses it."""
    Certificate.objects.filter(pk=issued.pk).update(stored_as=f"rtables/../{issued.dcc_stored_as}",
                                                    sha256=issued.dcc_sha256)
    client.force_login(people["signatory"])
    response = client.get(reverse("reports:pdf", args=[issued.number]))
    assert response.status_code == 503 and b"failed its integrity check" in response.content
    assert bucket.file(issued.dcc_stored_as) not in response.content


def test_restore_refuses_a_signed_manifest_naming_a_file_outside_the_storage(bucket, issued, tmp_path,
                                                                            transactional_db):
    """Even one signed with the lab's own key (an operator's mistake, a bug): nothing is written."""
    from django.core.management.base import CommandError

    from audit import backup
    from tests.audit.archives import with_manifest_edited

    archive = tmp_path / "lab.tar.gz"
    backup.create_backup(archive)
    planted = "rtables/ab/../../backups/lab-planted.tar.gz"

    def plant(manifest):
        manifest["files"][planted] = hashlib.sha256(b"planted").hexdigest()
        manifest["signature"] = backup._manifest_signature(manifest)

    edited = with_manifest_edited(archive, tmp_path / "edited.tar.gz", plant, {f"files/{planted}": b"planted"})
    before = bucket.keys()
    with pytest.raises(CommandError, match="names a file outside the file storage: 'rtables/ab/../../backups/"):
        call_command("restore", str(edited), "--older")
    assert bucket.keys() == before


# --- a storage that cannot be used --------------------------------------------------------------------------

def test_a_missing_bucket_is_named_on_readiness_check_healthz_and_the_upload_page(s3_server, settings, calibration,
                                                                                 people, client, seed_dir):
    from audit.apps import storage_check
    from reports.readiness import readiness

    settings.STORAGES = {**settings.STORAGES, **s3_server.storages("lab-no-such-bucket")}
    where = f"the S3 bucket lab-no-such-bucket at {s3_server.endpoint}"
    assert_unusable(client, people, calibration, seed_dir, where, "the bucket does not exist (S3_BUCKET)")
    with pytest.raises(storage.StorageUnavailable, match="the bucket does not exist"):
        _ = calibration.configuration.content  # an object store answers a missing bucket as a missing object
    content = b"beta,r_I,r_II\n7.5,20.0,20.0\n"
    with pytest.raises(storage.StorageUnavailable, match="the bucket does not exist"):  # boto3's upload error
        storage.store("rtables", content, ".csv")
    items = {item.key: item for item in readiness(calibration).items}
    assert items["storage_unavailable"].blocking
    [error, backups] = storage_check(None)
    assert error.id == "audit.E002"
    assert error.msg == f"the file storage cannot be used: {where}: the bucket does not exist (S3_BUCKET)"
    assert backups.msg.startswith("the backup storage cannot be used: ")


def test_an_endpoint_that_does_not_answer_is_said_so(s3_server, settings, calibration, people, client, seed_dir):
    from tests.servers import free_port

    down = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    settings.STORAGES = {**settings.STORAGES, **s3_server.storages("lab-files", S3_ENDPOINT_URL=down)}
    assert_unusable(client, people, calibration, seed_dir, f"the S3 bucket lab-files at {down}",
                    "the storage does not answer (S3_ENDPOINT_URL, S3_TIMEOUT_S)")


@pytest.mark.parametrize("wrong", ["key", "secret"])
def test_credentials_the_storage_refuses_are_said_so(s3_server, settings, calibration, people, client, seed_dir,
                                                     wrong):
    created = s3_server.new_bucket()
    iam = s3_server.client("iam")
    user = f"lab-{created.name}"
    iam.create_user(UserName=user)
    iam.put_user_policy(UserName=user, PolicyName="lab-files", PolicyDocument=json.dumps({
        "Version": "2012-10-17", "Statement": [{"Effect": "Allow", "Action": "s3:*", "Resource": "*"}]}))
    key = iam.create_access_key(UserName=user)["AccessKey"]
    given = {"AWS_ACCESS_KEY_ID": key["AccessKeyId"] if wrong == "secret" else "AKIANOTKNOWNTOTHELAB",
             "AWS_SECRET_ACCESS_KEY": key["SecretAccessKey"] + ("x" if wrong == "secret" else "")}
    s3_server.enforce_credentials(True)
    try:
        good = s3_server.storages(created.name, AWS_ACCESS_KEY_ID=key["AccessKeyId"],
                                  AWS_SECRET_ACCESS_KEY=key["SecretAccessKey"])
        settings.STORAGES = {**settings.STORAGES, **good}
        assert storage.unavailable() is None  # the right key and secret are let in: the refusal below is theirs
        settings.STORAGES = {**settings.STORAGES, **s3_server.storages(created.name, **given)}
        reason = {"key": "the storage does not know the access key (AWS_ACCESS_KEY_ID)",
                  "secret": "the secret key is not the access key's (AWS_SECRET_ACCESS_KEY)"}[wrong]
        assert_unusable(client, people, calibration, seed_dir, f"the S3 bucket {created.name} at "
                        f"{s3_server.endpoint}", reason)
    finally:
        s3_server.enforce_credentials(False)


def assert_unusable(client, people, calibration, seed_dir, where, reason):
    """The storage's fault, named in words on every surface that meets it, and never a 500."""
    trouble = storage.unavailable()
    assert (trouble.where, trouble.reason) == (where, reason)
    from reports.readiness import readiness

    items = {item.key: item for item in readiness(calibration).items}
    assert items["storage_unavailable"].reason == f"the file storage cannot be used: {where}: {reason}"

    health = client.get("/healthz")
    assert health.status_code == 503 and health.json()["storage"] == f"failed: {reason}"
    assert where not in health.content.decode()  # a public answer: the reason, not the bucket

    plate = calibration.plates.get()
    client.force_login(people["tech"])
    rows, events = RTable.objects.count(), AuditEvent.objects.count()  # (the storage cannot be listed to count)
    client.raise_request_exception = False
    remeasured = (seed_dir / "I-II.csv").read_bytes().replace(b"152.368", b"152.371")
    response = client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload("I-II-remeasured.csv", remeasured)], "fit_min_deg": "20", "cfl_criterion": "balanced",
        **once()})
    assert response.status_code == 503, response.status_code
    page = response.content.decode()
    assert "file storage cannot be reached just now; nothing was saved" in page and "Traceback" not in page
    assert response["Retry-After"] == "60"
    assert RTable.objects.count() == rows and AuditEvent.objects.count() == events  # nothing saved


def call_verify() -> tuple[int, str]:
    err = StringIO()
    try:
        call_command("verify_storage", stdout=StringIO(), stderr=err)
    except SystemExit as stopped:
        return stopped.code, err.getvalue()
    return 0, err.getvalue()


def _manifest_of(archive: bytes) -> bytes:
    import io
    import tarfile

    with tarfile.open(fileobj=io.BytesIO(archive), mode="r:gz") as opened:
        return opened.extractfile("manifest.json").read()


def test_the_backup_storage_is_the_buckets_backups_folder(bucket):
    assert storage.where(storages["backups"]) == f"the S3 bucket {bucket.name} at {bucket.server.endpoint}"
    assert storages["backups"].location == "backups" and storages["default"].location == "files"


# --- the settings -------------------------------------------------------------------------------------------

def manage(env: dict, *arguments) -> subprocess.CompletedProcess:
    from tests.servers import ROOT

    settled = {k: v for k, v in os.environ.items() if not k.startswith(("S3_", "AWS_", "STORAGE"))}
    return subprocess.run([sys.executable, "manage.py", *arguments], cwd=ROOT, env={**settled, **env},
                          capture_output=True, text=True, timeout=120)


def test_without_storage_the_files_stay_in_the_local_folders(settings):
    from config.settings.base import BASE_DIR

    done = manage({"DJANGO_SETTINGS_MODULE": "config.settings.base"}, "shell", "-c",
                  "from django.conf import settings; import json; print(json.dumps({k: v['BACKEND'] for k, v in "
                  "settings.STORAGES.items()})); print(settings.MEDIA_ROOT)")
    assert done.returncode == 0, done.stderr
    backends, media = done.stdout.splitlines()[-2:]
    assert json.loads(backends) == {"default": "django.core.files.storage.FileSystemStorage",
                                    "backups": "common.storage.BackupFolderStorage",
                                    "staticfiles": "django.contrib.staticfiles.storage.StaticFilesStorage"}
    assert media == str(BASE_DIR / "media")


def test_check_names_a_missing_bucket_without_a_traceback(s3_server):
    done = manage(s3_server.environment("lab-no-such-bucket"), "check")
    assert done.returncode == 1
    assert (f"audit.E002) the file storage cannot be used: the S3 bucket lab-no-such-bucket at {s3_server.endpoint}: "
            "the bucket does not exist (S3_BUCKET)") in done.stderr
    assert "Traceback" not in done.stderr
    created = s3_server.new_bucket()
    done = manage(s3_server.environment(created.name), "check")
    assert done.returncode == 0 and "no issues" in done.stdout, done.stderr


@pytest.mark.parametrize("changed, message", [
    ({"S3_BUCKET": ""}, "STORAGE=s3 needs S3_BUCKET, the bucket's name"),
    ({"AWS_SECRET_ACCESS_KEY": ""}, "AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY go together: AWS_SECRET_ACCESS_KEY "
                                    "is not set"),
    ({"S3_ADDRESSING_STYLE": "subdomain"}, "S3_ADDRESSING_STYLE must be path or virtual; got 'subdomain'"),
    ({"S3_ENDPOINT_URL": "minio:9000"}, "S3_ENDPOINT_URL must be an http:// or https:// address; got 'minio:9000'"),
    ({"S3_TIMEOUT_S": "nan"}, "S3_TIMEOUT_S must be a number of seconds from 0 to 300; got 'nan'"),
    ({"S3_TIMEOUT_S": "0"}, "S3_TIMEOUT_S must be a number of seconds from 0 to 300; got '0'"),
])
def test_a_storage_misconfigured_in_the_environment_stops_with_its_reason(s3_server, changed, message):
    from django.core.exceptions import ImproperlyConfigured

    from config.settings.object_storage import s3_storages

    with pytest.raises(ImproperlyConfigured) as refused:
        s3_storages(s3_server.environment("lab-files", **changed))
    assert str(refused.value).startswith(message)


def test_an_unknown_storage_stops_the_settings_with_its_name():
    done = manage({"STORAGE": "ftp", "DJANGO_SETTINGS_MODULE": "config.settings.base"}, "check")
    assert done.returncode != 0 and "STORAGE must be local or s3; got 'ftp'" in done.stderr


def test_a_fault_wrapped_by_the_client_is_still_named():
    """boto3 has wrapped an upload's answer in an error of its own (S3UploadFailedError, older releases): the
    answer it was raised from names the fault."""
    from boto3.exceptions import S3UploadFailedError
    from botocore.exceptions import ClientError

    answer = ClientError({"Error": {"Code": "NoSuchBucket"}, "ResponseMetadata": {"HTTPStatusCode": 404}},
                         "PutObject")
    try:
        try:
            raise answer
        except ClientError as error:
            raise S3UploadFailedError(f"Failed to upload: {error}") from error
    except S3UploadFailedError as wrapped:
        assert storage.describe(wrapped) == "the bucket does not exist (S3_BUCKET)"
    assert storage.describe(ValueError("not the storage's")) is None


def test_verify_audit_finds_the_newest_issued_pdfs_anchor_in_the_bucket(bucket, issued, table_owner):
    from audit import log as audit
    from tests.audit.test_insider import run_verify, truncate_from

    anchored = audit.anchors_in(bucket.file(issued.stored_as))[0][0]  # the head just before its issue
    truncate_from(anchored)
    status, out = run_verify()
    assert status == 1 and f"anchor: event {anchored} is recorded outside the database" in out
    assert f"Newest anchor found outside the database: event {anchored} (the issued PDF {issued.stored_as})" in out

