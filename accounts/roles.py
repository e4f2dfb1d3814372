"""The lab's roles: one name each, the one place they are written (permissions, services, demo, tests).

A role is a Django group of that name; one user may hold several (accounts/permissions.py)."""

TECHNICIAN = "Technician"
REVIEWER = "Reviewer"
SIGNATORY = "Signatory"
LAB_ADMIN = "Lab administrator"
AUDITOR = "Auditor"
CUSTOMER = "Customer"
STAFF_ROLES = (TECHNICIAN, REVIEWER, SIGNATORY, LAB_ADMIN, AUDITOR)
# The work each role does, for which a person holding it needs an authorisation in force (ISO/IEC 17025 6.2,
# accounts.models.Authorisation.Work); a lab administrator's is the administration itself, an auditor's the
# audit. A role whose grant awaits confirmation does not hold (accounts/permissions.py).
ROLE_WORK = {TECHNICIAN: "reduce", REVIEWER: "review", SIGNATORY: "sign", LAB_ADMIN: "administer", AUDITOR: "audit"}
WORK_ROLE = {work: role for role, work in ROLE_WORK.items()}

# Who may do what: each action a page or the API names, with the roles that may do it. The pages' decorators
# (accounts.abilities.action_required), the API's permission (accounts.permissions.RolePermission, by a view's
# ``write_action``) and the buttons read it; the services check the same abilities again.
ACTION_ROLES = {
    "record": (TECHNICIAN,),  # customers and cameras: create, edit
    "calibrator": (LAB_ADMIN,),  # calibrators and their configurations
    "calibration": (TECHNICIAN,),  # create, edit, add plates, upload, reduce, submit
    "review": (REVIEWER,),
    "issue": (SIGNATORY,),
    "amend": (SIGNATORY,),
    "revise": (TECHNICIAN, SIGNATORY),  # open a revision of an issued calibration to correct its certificate
    "invite": (LAB_ADMIN,),
    "accounts": (LAB_ADMIN,),  # staff accounts: invite, roles, deactivate
    "audit": (AUDITOR, LAB_ADMIN),
    "reverify": (AUDITOR, LAB_ADMIN),
}

# The demo lab's accounts (manage.py load_demo), one per role.
DEMO_USERS = {
    "tech": TECHNICIAN,
    "reviewer": REVIEWER,
    "signatory": SIGNATORY,
    "customer": CUSTOMER,
    "auditor": AUDITOR,
    "labadmin": LAB_ADMIN,
}
