"""The API's JSON parser: DRF's, refusing a NUL character in any string (PostgreSQL stores none; SQLite would
keep it silently) with 400, as the pages refuse it in a path, a query or a form field (config/security.py)."""

from rest_framework.exceptions import ParseError
from rest_framework.parsers import JSONParser


def _holds_nul(value) -> bool:
    if isinstance(value, str):
        return "\x00" in value
    if isinstance(value, dict):
        return any(_holds_nul(key) or _holds_nul(item) for key, item in value.items())
    if isinstance(value, list):
        return any(_holds_nul(item) for item in value)
    return False


class StrictJSONParser(JSONParser):
    def parse(self, stream, media_type=None, parser_context=None):
        data = super().parse(stream, media_type, parser_context)
        if _holds_nul(data):
            raise ParseError("The request holds a NUL character (\\u0000), which no field of this site accepts.")
        return data
