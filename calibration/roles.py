"""The lab's roles: one name each, the one place they are written (permissions, services, demo, tests).

A role is a Django group of that name; one user may hold several (calibration/permissions.py)."""

TECHNICIAN = "Technician"
REVIEWER = "Reviewer"
SIGNATORY = "Signatory"
LAB_ADMIN = "Lab administrator"
AUDITOR = "Auditor"
CUSTOMER = "Customer"
STAFF_ROLES = (TECHNICIAN, REVIEWER, SIGNATORY, LAB_ADMIN, AUDITOR)
# The work each role does, for which a person holding it needs an authorisation in force (ISO/IEC 17025 6.2,
# calibration.models.Authorisation.Work); a lab administrator's is the administration itself, an auditor's the
# audit. A role whose grant awaits confirmation does not hold (calibration/permissions.py).
ROLE_WORK = {TECHNICIAN: "reduce", REVIEWER: "review", SIGNATORY: "sign", LAB_ADMIN: "administer", AUDITOR: "audit"}
WORK_ROLE = {work: role for role, work in ROLE_WORK.items()}

# The demo lab's accounts (manage.py load_demo), one per role.
DEMO_USERS = {
    "tech": TECHNICIAN,
    "reviewer": REVIEWER,
    "signatory": SIGNATORY,
    "customer": CUSTOMER,
    "auditor": AUDITOR,
    "labadmin": LAB_ADMIN,
}
