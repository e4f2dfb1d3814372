"""Writes: every change to the lab's records goes through one of these, one module per topic.

Each service is keyword-only, runs in one transaction, and validates every
input before it saves anything: a rejected upload leaves the database as it
was. The staff's services are accounts/services.py; the certificates' reports/services.py.
"""

from calibration.services.equipment import (  # noqa: F401
    CERTIFICATE_TYPES,
    MAX_EQUIPMENT_CERTIFICATE_BYTES,
    calibrator_configuration_create,
    calibrator_create,
    certificate_file_problem,
    certificate_file_type,
    equipment_certificate_create,
)
from calibration.services.files import (  # noqa: F401
    MAX_FILE_NAME,
    STORED_SUFFIXES,
    NothingChanged,
    UploadedFile,
    UploadRejected,
    name_error,
    sha256_of,
    store_files,
    stored_fields,
)
from calibration.services.records import (  # noqa: F401
    CAMERA_IDENTITY,
    EDITED,
    CalibrationFrozen,
    Record,
    RecordRefused,
    calibration_create,
    calibration_revise,
    change_calibration,
    check_editable,
    check_record_change,
    check_record_create,
    editable,
    plate_create,
    record_create,
    record_update,
    specification_record,
)
from calibration.services.uploads import (  # noqa: F401
    plate_reduce,
    rtables_upload,
)
