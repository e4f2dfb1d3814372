"""An S3 server speaking HTTP on 127.0.0.1, started by the tests: moto's server mode in a thread of the test
process (offline, nothing but this machine). The lab reaches it as it reaches AWS S3, MinIO or Ceph RGW, with
``STORAGE=s3`` (config/settings/object_storage.py); the tests read and change its objects with boto3 directly,
never through the code under test."""

import json
import logging
import urllib.request
import uuid

from config.settings.object_storage import BACKUPS, FILES, s3_storages
from tests.servers import free_port

KEY_ID, SECRET, REGION = "lab-test-key", "lab-test-secret", "us-east-1"


class S3Server:
    def __init__(self):
        import boto3
        from moto.server import ThreadedMotoServer

        logging.getLogger("werkzeug").setLevel(logging.ERROR)  # not a line per request in the test's output
        self._boto3 = boto3
        self.port = free_port()
        self.server = ThreadedMotoServer(ip_address="127.0.0.1", port=self.port, verbose=False)
        self.server.start()
        self.endpoint = f"http://127.0.0.1:{self.port}"

    def stop(self):
        self.server.stop()

    def client(self, service: str = "s3", key_id: str = KEY_ID, secret: str = SECRET):
        return self._boto3.client(service, endpoint_url=self.endpoint, region_name=REGION, aws_access_key_id=key_id,
                                  aws_secret_access_key=secret)

    def new_bucket(self) -> "Bucket":
        name = f"lab-{uuid.uuid4().hex[:16]}"
        self.client().create_bucket(Bucket=name)
        return Bucket(self, name)

    def environment(self, bucket: str, **changed) -> dict:
        """The lab's environment for this server's ``bucket`` (README, Serving in production)."""
        return {"STORAGE": "s3", "S3_BUCKET": bucket, "S3_ENDPOINT_URL": self.endpoint, "S3_REGION": REGION,
                "S3_ADDRESSING_STYLE": "path", "AWS_ACCESS_KEY_ID": KEY_ID, "AWS_SECRET_ACCESS_KEY": SECRET,
                "S3_TIMEOUT_S": "5", **changed}

    def storages(self, bucket: str, **changed) -> dict:
        files, backups = s3_storages(self.environment(bucket, **changed))
        return {"default": files, "backups": backups}

    def enforce_credentials(self, enforce: bool):
        """moto checks signatures and access keys only when told to (its IAM emulation), for the whole server."""
        request = urllib.request.Request(f"{self.endpoint}/moto-api/reset-auth", data=b"0" if enforce else b"inf",
                                         method="POST", headers={"Content-Type": "text/plain"})
        assert json.loads(urllib.request.urlopen(request, timeout=10).read())["status"] == "ok"


class Bucket:
    """A bucket of the test's own on the server, read and written with boto3 directly."""

    def __init__(self, server: S3Server, name: str):
        self.server, self.name = server, name
        self.client = server.client()

    def get(self, key: str) -> bytes:
        return self.client.get_object(Bucket=self.name, Key=key)["Body"].read()

    def put(self, key: str, content: bytes):
        self.client.put_object(Bucket=self.name, Key=key, Body=content)

    def file(self, stored_as: str) -> bytes:
        """The object of a stored file (its name in the lab's records)."""
        return self.get(f"{FILES}/{stored_as}")

    def keys(self, prefix: str = "") -> list[str]:
        pages = self.client.get_paginator("list_objects_v2").paginate(Bucket=self.name, Prefix=prefix)
        return sorted(entry["Key"] for page in pages for entry in page.get("Contents", ()))

    def backups(self) -> list[str]:
        return self.keys(f"{BACKUPS}/")

    def delete(self, key: str):
        self.client.delete_object(Bucket=self.name, Key=key)
