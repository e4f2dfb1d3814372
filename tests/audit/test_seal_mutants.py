"""The seals, each rule held by a test that fails when it is broken (the mutants of audit/seals.py that the
insider tests let through: scripts/mutate.py). Records are saved through the ORM (each save seals them,
audit/signals.py); the insider changes rows with ``QuerySet.update``, which sends no signal."""

import pytest

from audit import log as audit
from audit import seals
from audit.models import AuditEvent
from calibration.models import Customer

KEY_OLD, KEY_NEW = "old:" + "o" * 32, "new:" + "n" * 32


# a customer's address parts (calibration/migrations/0036), sealed with the rest, here all empty
PARTS = {"street": "", "post_code": "", "city": "", "country": ""}


def latest_seal(obj):
    return AuditEvent.objects.filter(kind="seal", object_type=obj._meta.label_lower,
                                     object_id=str(obj.pk)).order_by("-id").first()


@pytest.fixture
def customer(db):
    return Customer.objects.create(name="Aero Mapping", address="1 Field Road", contact="Ann")


def test_a_saved_record_is_sealed_with_every_fact_and_again_only_when_one_changes(customer):
    seal = latest_seal(customer)
    assert seal.data == {"facts": {"name": "Aero Mapping", "address": "1 Field Road", **PARTS, "contact": "Ann"}}
    assert seals.unsealed(customer) == []
    count = AuditEvent.objects.filter(kind="seal").count()
    customer.save()
    assert AuditEvent.objects.filter(kind="seal").count() == count
    customer.contact = "Bob"
    customer.save()
    assert latest_seal(customer).data == {"facts": {"name": "Aero Mapping", "address": "1 Field Road", **PARTS,
                                                    "contact": "Bob"}}


def test_what_a_record_differs_in_is_named_sorted(customer):
    Customer.objects.filter(pk=customer.pk).update(name="Other", address="2 Road")
    customer.refresh_from_db()
    assert seals.unsealed(customer) == ["address", "name"]
    assert f"customer {customer.pk}: differs from its seal (event {latest_seal(customer).id}) in address, name: " \
           "changed outside the application" in seals.check()


def test_a_record_without_a_seal_is_named(db):
    fresh = Customer(name="Planted")
    Customer.objects.bulk_create([fresh])  # no signal: no seal
    planted = Customer.objects.get(name="Planted")
    assert seals.unsealed(planted) == ["no seal"]
    assert f"customer {planted.pk}: no seal in the audit log (written outside the application?)" in seals.check()


def test_a_seal_made_with_a_key_no_longer_held_is_left_to_the_chain_check(db, settings):
    settings.AUDIT_KEYS = KEY_OLD
    customer = Customer.objects.create(name="Sealed with the old key")
    assert latest_seal(customer).key_id == "old"
    Customer.objects.filter(pk=customer.pk).update(contact="Changed")
    customer.refresh_from_db()
    assert seals.unsealed(customer) == ["contact"]
    settings.AUDIT_KEYS = KEY_NEW  # the key rotated out: the chain check names every event made with it
    assert seals.unsealed(customer) == []
    assert any("made with key 'old', which this server does not hold" in problem for problem in audit.verify())
    settings.AUDIT_KEYS = f"{KEY_NEW},{KEY_OLD}"  # kept to check: the difference is found again
    assert seals.unsealed(customer) == ["contact"]


def test_complete_adds_the_facts_an_older_seal_lacks_and_keeps_what_it_said(customer):
    audit.record(AuditEvent.Kind.SEAL, obj=customer, data={"facts": {"name": "Aero Mapping", "contact": "Before"}})
    count = AuditEvent.objects.filter(kind="seal").count()
    seals.complete(customer)
    assert AuditEvent.objects.filter(kind="seal").count() == count + 1
    # the address comes from the record; the contact stays what the older seal said, and differs
    assert latest_seal(customer).data == {"facts": {"name": "Aero Mapping", "address": "1 Field Road", **PARTS,
                                                    "contact": "Before"}}
    assert seals.unsealed(customer) == ["contact"]
    seals.complete(customer)  # nothing more to add: no new seal
    assert AuditEvent.objects.filter(kind="seal").count() == count + 1


def test_complete_seals_a_record_that_has_no_seal(db):
    Customer.objects.bulk_create([Customer(name="Unsealed")])
    record = Customer.objects.get(name="Unsealed")
    seals.complete(record)
    assert seals.unsealed(record) == [] and latest_seal(record).data["facts"]["name"] == "Unsealed"


def test_before_the_applications_own_save_the_rows_it_inserted_in_bulk_are_left_out(calibration):
    from calibration.models import RTable

    rtable = RTable.objects.filter(plate__calibration=calibration).first()
    rtable.measurements.filter(pk=rtable.measurements.order_by("pk").first().pk).update(r_mm=1.0)
    assert seals.unsealed(rtable) == ["measurements_sha256"]
    assert seals.unsealed(rtable, before_save=True) == []
    RTable.objects.filter(pk=rtable.pk).update(sha256="0" * 64)
    rtable.refresh_from_db()
    assert seals.unsealed(rtable, before_save=True) == ["sha256"]


def test_a_fact_an_older_seal_lacks_or_the_record_no_longer_has_is_not_a_difference(customer):
    """A seal written before a fact was sealed (or after one was dropped) compares the facts both hold."""
    audit.record(AuditEvent.Kind.SEAL, obj=customer, data={"facts": {"name": "Aero Mapping", "contact": "Ann",
                                                                     "retired_field": "x"}})
    assert seals.unsealed(customer) == []
    assert not [problem for problem in seals.check() if problem.startswith(f"customer {customer.pk}:")]


def test_a_users_credential_is_checked_with_the_key_its_seal_was_made_with(db, settings):
    from tests.factories import make_user

    settings.AUDIT_KEYS = KEY_OLD
    user = make_user("sealed-under-the-old-key")
    assert latest_seal(user).key_id == "old"
    settings.AUDIT_KEYS = f"{KEY_NEW},{KEY_OLD}"  # rotated: new seals with the new key, the old one kept to check
    assert seals.unsealed(user) == []
    type(user).objects.filter(pk=user.pk).update(password="md5$planted$0123")
    user.refresh_from_db()
    assert seals.unsealed(user) == ["credential"]


def test_a_users_seal_without_its_credential_does_not_vouch_for_the_password(db):
    from tests.factories import make_user

    user = make_user("sealed-without-credential")
    facts = {name: value for name, value in latest_seal(user).data["facts"].items() if name != "credential"}
    audit.record(AuditEvent.Kind.SEAL, obj=user, data={"facts": facts})
    assert seals.unsealed(user) == ["credential"]


def test_a_reductions_results_are_sealed_by_content_whatever_their_keys_order_and_its_r_tables_by_id(calibration):
    """Postgres's jsonb gives a result's keys back in its own order: the hash is of the content, keys sorted."""
    reduction = calibration.plates.get().reductions.get()
    assert latest_seal(reduction).data["facts"]["rtable_ids"] == sorted(reduction.rtables.values_list("pk",
                                                                                                      flat=True))
    reduction.result = dict(reversed(list(reduction.result.items())))
    assert seals.unsealed(reduction) == []
