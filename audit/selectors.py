"""What the audit pages read of the log, beyond its rows."""

from audit.log import model_of


def named(events) -> list:
    """The events, each with ``object_name``: its object as a person names it ("certificate CAL-2026-0001",
    "Plate 1A"), not its table and id; one query per kind of object. An object that no longer reads (a
    model gone) keeps its table and id."""
    events = list(events)
    wanted: dict[str, set] = {}
    for event in events:
        if event.object_type and str(event.object_id).isdigit():
            wanted.setdefault(event.object_type, set()).add(int(event.object_id))
    names = {}
    for object_type, ids in wanted.items():
        try:
            model = model_of(object_type)
        except (LookupError, ValueError):
            continue
        found = model._default_manager.filter(pk__in=ids)
        if object_type in ON_PLATES:
            found = found.select_related("plate")
        for obj in found:
            names[(object_type, str(obj.pk))] = _name(obj)
    for event in events:
        event.object_name = names.get((event.object_type, str(event.object_id)),
                                      f"{event.object_type} {event.object_id}".strip())
    return events


# Records that name themselves: an evaluation ("Certified figures of …"); a decision is said to be one
KINDS = {"calibration.certifiedevaluation": "",
         "calibration.modelcheckdecision": "model check decision:"}


# A plate's files and reductions as the timeline's records name them: with their plate
ON_PLATES = {"calibration.rtable": "R-table {o.file_name} (plate {o.plate.label})",
             "calibration.fiducialfile": "Fiducial file {o.file_name} (plate {o.plate.label})",
             "calibration.reduction": "Reduction {o.pk} (plate {o.plate.label})"}


def _name(obj) -> str:
    if obj._meta.label_lower in ON_PLATES:
        return ON_PLATES[obj._meta.label_lower].format(o=obj)
    text = str(obj)
    kind = KINDS.get(obj._meta.label_lower, str(obj._meta.verbose_name))
    return text if not kind or text.lower().startswith(kind.lower()) else f"{kind} {text}"
