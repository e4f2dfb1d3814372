"""ISO 3166-1 alpha-2: the 249 officially assigned country codes, as the IANA time zone database lists them
(iso3166.tab, the file Python's tzdata package ships). A Digital Calibration Certificate states the laboratory's
country and the customer's by these codes, and PTB's rule checker rejects any other (reports/dcc.py)."""

ISO_3166_ALPHA_2 = frozenset("""
AD AE AF AG AI AL AM AO AQ AR AS AT AU AW AX AZ BA BB BD BE BF BG BH BI BJ BL BM BN BO BQ BR BS BT BV BW BY BZ CA CC
CD CF CG CH CI CK CL CM CN CO CR CU CV CW CX CY CZ DE DJ DK DM DO DZ EC EE EG EH ER ES ET FI FJ FK FM FO FR GA GB GD
GE GF GG GH GI GL GM GN GP GQ GR GS GT GU GW GY HK HM HN HR HT HU ID IE IL IM IN IO IQ IR IS IT JE JM JO JP KE KG KH
KI KM KN KP KR KW KY KZ LA LB LC LI LK LR LS LT LU LV LY MA MC MD ME MF MG MH MK ML MM MN MO MP MQ MR MS MT MU MV MW
MX MY MZ NA NC NE NF NG NI NL NO NP NR NU NZ OM PA PE PF PG PH PK PL PM PN PR PS PT PW PY QA RE RO RS RU RW SA SB SC
SD SE SG SH SI SJ SK SL SM SN SO SR SS ST SV SX SY SZ TC TD TF TG TH TJ TK TL TM TN TO TR TT TV TW TZ UA UG UM US UY
UZ VA VC VE VG VI VN VU WF WS YE YT ZA ZM ZW
""".split())


def is_country_code(code: str) -> bool:
    """Whether ``code`` is an officially assigned ISO 3166-1 alpha-2 code (upper case, as the DCC writes it)."""
    return code in ISO_3166_ALPHA_2


def validate_country_code(code: str) -> None:
    """A model field's validator: an ISO 3166-1 alpha-2 code in capitals, or nothing."""
    from django.core.exceptions import ValidationError

    if code and not is_country_code(code):
        raise ValidationError(f"{code!r} is not an ISO 3166-1 alpha-2 country code (two capitals, e.g. DE, GB, US).")
