"""A backup archive rewritten with its manifest edited, as an insider with the file would (tests/audit)."""

import io
import json
import tarfile


def with_manifest_edited(archive, edited, edit, extra: dict[str, bytes] | None = None):
    """``archive`` copied to ``edited`` with ``edit(manifest)`` applied to its manifest.json, and the members
    ``extra`` (name: bytes) added; returns ``edited``."""
    with tarfile.open(archive) as source, tarfile.open(edited, "w:gz") as target:
        for member in source.getmembers():
            content = source.extractfile(member).read()
            if member.name == "manifest.json":
                manifest = json.loads(content)
                edit(manifest)
                content = json.dumps(manifest).encode()
            member.size = len(content)
            target.addfile(member, io.BytesIO(content))
        for name, content in (extra or {}).items():
            info = tarfile.TarInfo(name)
            info.size = len(content)
            target.addfile(info, io.BytesIO(content))
    return edited
