"""Mutation testing of the code that makes the main claims true (`make mutate`, by hand; not in CI).

The claims: a certificate's PDF or DCC signature is judged genuine only when it is; the seals find a record
changed outside the application; the audit chain and its anchors find an edited, deleted or truncated log; a
form's one-time token acts once; readiness blocks what must not be issued; a row whose banks were swapped is
named. Each function that decides one of them is mutated (cosmic-ray, one mutant at a time) and the tests
that cover it are run against each mutant: a mutant the tests do not notice is a claim the tests do not hold.

WHERE TO UPDATE: everything this run needs is the table TARGETS below: one row per module, the functions
mutated in it (qualified names, as ``Class.method``; "*" for the whole module) and the test files or test
ids run against its mutants, fastest first (the run stops at a mutant's first failing test). When a module
moves or a function is renamed, change its row; the script stops with the name it cannot find rather than
mutate nothing. A survivor that no test can kill (an equivalent mutant) goes in EQUIVALENT with its reason;
the script prints those apart and fails on any other survivor.

WHAT IS MUTATED: only the lines of the listed functions (with their decorators), by cosmic-ray's core
operators, with its operator families cut to the mutations that change a claim's logic rather than the
twelve-way replacement of every operator (OPERATORS below): each arithmetic operator by one other (+ and -,
* and /, ...), each comparison by its negation and its boundary (== and !=, < by <= and >=, is and is not),
unary operators removed or their sign flipped, and every number (+1, -1), boolean, and/or, not, loop,
exception handler and decorator. Nothing in a type annotation, nothing outside the listed functions, no
string literal.

HOW: the tree (tracked and untracked files, not ignored ones) is copied to a temporary folder and mutated
there, never in the work tree; each row's tests first run unmutated (they must pass); every mutant's test
run starts from a copy of one test database migrated once (same migrations as pytest-django's own); pytest
runs on one process. Outcomes: killed (a test failed), survived, timeout (the tests ran past 3x their
unmutated time + 30 s: a loop that never ends, counted as found), incompetent (the tests could not run at
all: the mutated module no longer imports, say).

    make mutate                                   every row
    make mutate ONLY=audit/seals.py               one row (or several, comma-separated)
    python scripts/mutate.py --list               the rows, their functions' lines and mutant counts
"""

import argparse
import ast
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Target:
    path: str
    functions: tuple[str, ...]
    tests: tuple[str, ...]


T = Target
# -- the table: module, the functions that decide its claim, the tests run against their mutants ------------
TARGETS = [
    # the signature verdicts: what a PDF or DCC says of its signature (in the confined child), the parent's
    # call of it, and the verdict the verify page and verify_certificate give
    T("reports/examination.py",
      ("Examination.genuine_signature", "Examination.from_dict", "kind_of", "examine_file", "_last_byte_range",
       "_examine_pdf", "_unsigned_parts", "_examine_dcc", "_verified_dcc", "_named"),
      ("tests/reports/test_verdict_mutants.py", "tests/reports/test_verify_hostile.py",
       "tests/reports/test_signatures.py", "tests/reports/test_signing_apart.py",
       "tests/reports/test_long_term_signatures.py")),
    T("reports/signing.py", ("examine",),
      ("tests/reports/test_verdict_mutants.py", "tests/reports/test_verify_hostile.py",
       "tests/reports/test_signatures.py", "tests/reports/test_signing_apart.py")),
    T("reports/selectors.py", ("examination_verdict",),
      ("tests/reports/test_verdict_page_mutants.py", "tests/reports/test_signatures.py",
       "tests/reports/test_verify_hostile.py")),
    T("reports/views.py", ("verify", "_checked_upload"),
      ("tests/reports/test_verdict_page_mutants.py", "tests/reports/test_signatures.py",
       "tests/reports/test_verify_hostile.py", "tests/reports/test_integrity.py")),
    # re-verification: the figures recomputed and compared
    T("reports/reverify.py", ("_reverify", "_stated_configuration", "_reverify_certified", "_compare"),
      ("tests/reports/test_reverify_mutants.py", "tests/reports/test_reverify.py",
       "tests/reports/test_integrity.py::test_reverify_checks_the_stated_configuration")),
    # the seals
    T("audit/seals.py", ("*",),
      ("tests/audit/test_seal_mutants.py", "tests/audit/test_seals.py", "tests/audit/test_seals_everywhere.py",
       "tests/audit/test_seals_in_progress.py")),
    # the audit chain, its keys and anchors, and verify_audit's core
    T("audit/log.py", ("*",),
      ("tests/audit/test_chain_mutants.py", "tests/audit/test_insider.py", "tests/audit/test_insider_backups.py",
       "tests/audit/test_log.py")),
    T("audit/keys.py", ("parse_audit_keys",),
      ("tests/audit/test_chain_mutants.py",
       "tests/calibration/test_hardening.py::test_the_system_check_refuses_a_short_audit_key_in_any_environment",
       "tests/calibration/test_hardening.py::test_production_settings_refuse_a_short_or_malformed_audit_key",
       "tests/audit/test_insider.py::test_keys_rotate_and_old_events_still_verify")),
    T("audit/management/commands/verify_audit.py", ("Command.handle", "_anchor_bytes", "newest_anchors",
                                                    "_newest_stored", "_read"),
      ("tests/audit/test_chain_mutants.py", "tests/audit/test_insider.py", "tests/audit/test_insider_backups.py",
       "tests/audit/test_seals.py")),
    # the once-tokens (each row's tests: those written for its mutants first, they are the quickest)
    T("common/once.py", ("*",), ("tests/calibration/test_once_mutants.py", "tests/common/test_once.py")),
    # readiness: the blocking and advisory rules
    T("reports/readiness.py",
      ("Readiness.blocking", "Readiness.advisory", "Readiness.ready", "Readiness.refusal", "readiness",
       "_repeated_rtables", "_parameters", "_swapped_rows", "needs_decision", "decision_settles",
       "_model_check", "_temperature", "_evidence", "_equipment", "_laboratory", "_timestamps", "_advisories"),
      ("tests/reports/test_readiness_mutants.py", "tests/reports/test_named_readings.py",
       "tests/reports/test_readiness.py", "tests/reports/test_signing_apart.py",
       "tests/reports/test_long_term_signatures.py")),
    # the swap detector, and how the plate page and readiness name a swapped row
    T("calibration/selectors.py", ("swapped",),
      ("tests/reports/test_readiness.py::test_banks_swapped_in_one_row_are_named_and_block_the_submission",
       "tests/calibration/test_upload_findings.py")),
    # the F test of the 2-theta term at its 1 % level (which distortion model a certificate states)
    T("calibration/reduction/adjustment/selection.py", ("choose_model", "_test_asymmetry", "_nested_test",
                                                        "_chi2_without"),
      ("tests/reduction/test_f_test_mutants.py",
       "tests/reduction/test_adjustment.py::test_the_radial_model_is_kept_when_the_test_does_not_ask_for_more",
       "tests/reduction/test_adjustment.py::test_noise_free_asymmetric_lens_is_found_by_the_test_and_given_back",
       "tests/reduction/test_systematics.py::test_the_f_test_rejects_the_radial_model_of_a_radial_lens_at_its_level")),
    # the coverage statements: k from the effective degrees of freedom, the 95 % interval and region
    T("calibration/reduction/adjustment/quantities.py", ("coverage_factor", "Quantity.coverage_factor",
                                                         "Quantity.expanded_uncertainty", "Quantity.interval_95",
                                                         "Quantity.scaled", "Quantity.to_dict", "region_95"),
      ("tests/reduction/test_quantity_mutants.py",
       "tests/reduction/test_adjustment.py::test_every_quantity_states_its_coverage_factor_and_degrees_of_freedom",
       "tests/reduction/test_adjustment.py::test_95_percent_intervals_cover_the_truth_of_1000_noisy_calibrations")),
    # the swap detector
    T("calibration/reduction/plate.py", ("swapped_angles", "DiameterResult.swapped_beta_deg"),
      ("tests/reduction/test_swap_mutants.py", "tests/reduction/test_swapped.py",
       "tests/reports/test_readiness.py::test_banks_swapped_in_one_row_are_named_and_block_the_submission")),
    # the reader's own check: an r whose focal length is 5 % off the table's (banks swapped, a wrong unit)
    T("calibration/reduction/readers.py", ("_check_focal_spread",),
      ("tests/reduction/test_swap_mutants.py",
       "tests/calibration/test_reduce_command.py::test_bad_rtable_gives_one_line_with_file_line_and_reason",
       "tests/reduction/test_readers.py")),
]

# -- survivors no test can kill: (path, function, operator, the source line as written, reason) -------------
# (where one operator mutates a line in several ways, "line as written => line as mutated" names the one)
EQUIVALENT = [
    ("reports/readiness.py", "_repeated_rtables", "NumberReplacer",
     "values = tuple(np.round(np.concatenate([parsed.r_first_mm, parsed.r_second_mm]), 6)) => "
     "values = tuple(np.round(np.concatenate([parsed.r_first_mm, parsed.r_second_mm]), 7))",
     "a tolerance, not a rule: r is measured to 0.1 um (4 decimals in mm), so two r-tables a comparator writes "
     "are equal at 5, 6 or 7 decimals alike; the digits only absorb the float noise of parsing"),
    ("reports/readiness.py", "_repeated_rtables", "NumberReplacer",
     "values = tuple(np.round(np.concatenate([parsed.r_first_mm, parsed.r_second_mm]), 6)) => "
     "values = tuple(np.round(np.concatenate([parsed.r_first_mm, parsed.r_second_mm]), 5))",
     "the same tolerance: r is measured to 0.1 um (4 decimals in mm)"),
    ("reports/readiness.py", "_advisories", "NumberReplacer",
     "orientations = {round(plate.orientation_deg % 360.0, 6) for plate in plates} => "
     "orientations = {round(plate.orientation_deg % 360.0, 5) for plate in plates}",
     "a tolerance for the float noise of a typed angle (plates are turned by whole quarters, 90 degrees): one "
     "hundred-thousandth or one millionth of a degree alike"),
    ("calibration/reduction/adjustment/selection.py", "_nested_test", "ReplaceComparisonOperator_Lt_LtE",
     "rejects = bool(p_value < MODEL_TEST_LEVEL)",
     "< and <= differ only at a p-value of exactly 0.01, which the F distribution's survival function of a "
     "statistic computed from measured residuals does not return"),
    ("reports/reverify.py", "_compare", "NumberReplacer",
     'if path.rsplit(".", 1)[-1] in ("beta_deg", "fit_min_deg", "orientation_deg", "t"): => '
     'if path.rsplit(".", 2)[-1] in ("beta_deg", "fit_min_deg", "orientation_deg", "t"):',
     "the last part after a dot is the same whether the path is split once or twice from the right"),
    ("reports/examination.py", "_unsigned_parts", "NumberReplacer",
     "signature = signatures[0] => signature = signatures[ -1]",
     "reached only with exactly one signature (two or more are named in the branch before): its first is its "
     "last"),
    ("reports/examination.py", "_unsigned_parts", "NumberReplacer",
     'if len(references) != 1 or references[0].get("URI") != "": => '
     'if len(references) != 1 or references[ -1].get("URI") != "":',
     "the reference is read only when there is exactly one (the 'or' stops at any other count): its first is "
     "its last"),
    ("reports/examination.py", "_unsigned_parts", "ReplaceOrWithAnd",
     "if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:",
     "with load_dtd=False (the DCC parser's) lxml reads both from the one internal subset: docinfo.doctype is "
     "non-empty exactly when docinfo.internalDTD is not None, so 'or' and 'and' agree on every document"),
    ("reports/examination.py", "_examine_dcc", "ReplaceTrueWithFalse",
     "parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, remove_comments=False, "
     "=> parser = etree.XMLParser(resolve_entities=False, no_network=False, huge_tree=False, remove_comments=False,",
     "with load_dtd=False and resolve_entities=False (the same parser's) lxml fetches nothing, from the network or "
     "elsewhere: no_network is a second lock on a door the other two keep shut (an entity is left unexpanded, "
     "tests/reports/test_verdict_mutants.py)"),
    ("reports/reverify.py", "_reverify_certified", "NumberReplacer",
     "fresh = adjust(plates[0][1].configuration, plates, inputs)",
     "the first plate's configuration or the last's: one, since a certificate's plates are all reduced on its "
     "calibration's configuration (reports/certification.py refuses another); a reduction moved to another in "
     "the database is listed as 'stated calibrator configuration' either way, and reverify exits 1"),
    ("calibration/reduction/readers.py", "_check_focal_spread", "ReplaceComparisonOperator_Gt_GtE",
     "if spread > MAX_FOCAL_SPREAD:",
     "a spread of exactly 5.000...% (a float r / tan(beta) against the median) is met by no table that can be "
     "written: > and >= differ at that one number only"),
    ("audit/log.py", "*", "ReplaceBinaryOperator_Mul_Div",
     'def record(kind: str, *, user=None, username: str = "", obj=None, data: dict | None = None) -> AuditEvent:',
     "'/' for '*' makes kind positional-only, and every caller passes it by position, and lets the others be "
     "passed by position as well, and every caller names them: no call binds differently"),
    ("audit/seals.py", "*", "ReplaceBinaryOperator_Mul_Div",
     "def seal(obj, *, user=None, created: bool = False) -> None:",
     "'/' for '*' only lets user and created be passed by position as well; every caller (audit/signals.py, "
     "complete, migration audit/0003) names them, so no call binds differently"),
    ("audit/seals.py", "*", "ReplaceBinaryOperator_Mul_Div",
     "def unsealed(obj, *, before_save: bool = False) -> list[str]:",
     "'/' for '*' only lets before_save be passed by position as well; every caller names it"),
    ("audit/seals.py", "*", "NumberReplacer", "for obj in queryset.iterator(chunk_size=500):",
     "the rows fetched per query: every row is read and checked whatever the size, in the same order"),
    ("common/once.py", "*", "ReplaceTrueWithFalse",
     "return None if cache.add(_key(token), True, timeout=TTL_S) else ALREADY_RECEIVED",
     "the value stored under a used token is never read: the key's presence is the use (cache.add answers "
     "whether it was absent, whatever the value)"),
]

# -- the operators: cosmic-ray's core ones, each family cut to the replacements named in the docstring -------
_BINARY = {"Add": "Sub", "Sub": "Add", "Mul": "Div", "Div": "Mul", "FloorDiv": "Div", "Mod": "FloorDiv",
           "Pow": "Mul", "LShift": "RShift", "RShift": "LShift", "BitOr": "BitAnd", "BitAnd": "BitOr",
           "BitXor": "BitOr"}
_COMPARISON = {"Eq": ("NotEq",), "NotEq": ("Eq",), "Lt": ("LtE", "GtE"), "LtE": ("Lt", "Gt"),
               "Gt": ("GtE", "LtE"), "GtE": ("Gt", "Lt"), "Is": ("IsNot",), "IsNot": ("Is",)}
OPERATORS = {
    *(f"core/ReplaceBinaryOperator_{a}_{b}" for a, b in _BINARY.items()),
    *(f"core/ReplaceComparisonOperator_{a}_{b}" for a, bs in _COMPARISON.items() for b in bs),
    *(f"core/ReplaceUnaryOperator_{a}" for a in ("USub_UAdd", "UAdd_USub", "Delete_Not", "Delete_USub",
                                                  "Delete_Invert")),
    *(f"core/{name}" for name in ("AddNot", "ExceptionReplacer", "NumberReplacer", "RemoveDecorator",
                                  "ReplaceAndWithOr", "ReplaceOrWithAnd", "ReplaceTrueWithFalse",
                                  "ReplaceFalseWithTrue", "ReplaceBreakWithContinue", "ReplaceContinueWithBreak",
                                  "ZeroIterationForLoop")),
}

OUTCOME = "mutate-outcome:"


# -- the functions' lines ------------------------------------------------------------------------------------

def function_lines(path: Path, names) -> dict[str, tuple[int, int]]:
    """(first, last) line of each named function or method (decorators included); "*": the whole file."""
    source = path.read_text()
    if names == ("*",):
        return {"*": (1, len(source.splitlines()))}
    found = {}

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                first = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                found[name] = (first, child.end_lineno)
                walk(child, f"{name}.")

    walk(ast.parse(source), "")
    missing = [name for name in names if name not in found]
    if missing:
        sys.exit(f"scripts/mutate.py: {path.relative_to(path.parents[len(path.parents) - 1])}: no function "
                 f"{', '.join(missing)} (moved or renamed? update TARGETS)")
    return {name: found[name] for name in names}


def annotation_spans(path: Path) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Where the file's type annotations are: a mutated annotation breaks the import, it tests nothing."""
    spans = []
    for node in ast.walk(ast.parse(path.read_text())):
        notes = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            notes.append(node.returns)
        elif isinstance(node, ast.arg):
            notes.append(node.annotation)
        elif isinstance(node, ast.AnnAssign):
            notes.append(node.annotation)
        spans += [((n.lineno, n.col_offset), (n.end_lineno, n.end_col_offset)) for n in notes if n is not None]
    return spans


def function_at(ranges: dict[str, tuple[int, int]], line: int) -> str | None:
    inside = [(last - first, name) for name, (first, last) in ranges.items() if first <= line <= last]
    return min(inside)[1] if inside else None


# -- running the tests of one row (the test command of cosmic-ray, run in the copy) --------------------------

def pytest_command(target: Target) -> list[str]:
    return [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "mutate_plugin",
            "--reuse-db", *target.tests]


def run_tests(index: int) -> int:
    """The row's tests against whatever is on disk: exit 0 when they pass; else 1, after a line that says
    whether they failed (killed) or could not run (incompetent)."""
    target = TARGETS[index]
    done = subprocess.run(pytest_command(target), cwd=Path.cwd(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    sys.stdout.write(done.stdout.decode(errors="replace")[-20000:])
    if done.returncode == 0:
        return 0
    print(OUTCOME, "killed" if done.returncode == 1 else f"incompetent (pytest exit {done.returncode})")
    return 1


# -- a session -----------------------------------------------------------------------------------------------

def copy_tree(destination: Path) -> None:
    names = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           check=True, capture_output=True).stdout.decode().split("\0")
    for name in filter(None, names):
        source = ROOT / name
        if source.is_file() and not source.is_symlink():
            (destination / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, destination / name)
    # the plugin that starts each test run from the migrated template database
    (destination / "scripts" / "mutate_plugin.py").write_text(PLUGIN)


PLUGIN = '''"""Written by scripts/mutate.py: each test run starts from one migrated database (MUTATE_DB_TEMPLATE)."""
import os
import shutil

import pytest


@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    from django.conf import settings

    template = os.environ.get("MUTATE_DB_TEMPLATE")
    database = settings.DATABASES["default"]
    if template and database["ENGINE"] == "django.db.backends.sqlite3":
        shutil.copyfile(template, database["TEST"]["NAME"])
'''

TEMPLATE_SCRIPT = '''
import shutil, sys
import django
django.setup()
from django.db import connection
name = connection.creation.create_test_db(verbosity=0, autoclobber=True, serialize=False)
connection.close()
shutil.copyfile(name, sys.argv[1])
'''


def environment(work: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "PYTEST_ADDOPTS")}
    tmp = work / "tmp"
    tmp.mkdir(exist_ok=True)
    env.update(TMPDIR=str(tmp), PYTHONPATH=str(work / "scripts"), PYTHONDONTWRITEBYTECODE="1",
               DJANGO_SETTINGS_MODULE="config.settings.test", MUTATE_DB_TEMPLATE=str(work / "template.sqlite3"),
               HYPOTHESIS_PROFILE="dev")
    return env


def init_session(work: Path, index: int, timeout: float, env) -> Path:
    """A cosmic-ray session of row ``index``: every mutant of its file, those outside its functions or of an
    operator left out marked skipped."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    target = TARGETS[index]
    config = work / f"row-{index}.toml"
    session = work / f"row-{index}.sqlite"
    command = f"{sys.executable} {work / 'scripts' / 'mutate.py'} --run-tests {index}"
    config.write_text(f"[cosmic-ray]\nmodule-path = {json.dumps(target.path)}\ntimeout = {timeout:.0f}\n"
                      f"excluded-modules = []\ntest-command = {json.dumps(command)}\n"
                      "[cosmic-ray.distributor]\nname = \"local\"\n")
    subprocess.run([sys.executable, "-m", "cosmic_ray.cli", "init", str(config), str(session), "--force"],
                   cwd=work, env=env, check=True)
    ranges = function_lines(work / target.path, target.functions)
    annotations = annotation_spans(work / target.path)
    with use_db(str(session), WorkDB.Mode.open) as db:
        skipped = [item.job_id for item in db.pending_work_items
                   if any(m.operator_name not in OPERATORS or function_at(ranges, m.start_pos[0]) is None
                          or any(a <= tuple(m.start_pos) < b for a, b in annotations) for m in item.mutations)]
        db.set_multiple_results(skipped, WorkResult(output="outside the claims' functions or operators",
                                                    worker_outcome=WorkerOutcome.SKIPPED))
    return config, session


def outcomes(work: Path, index: int, session: Path) -> list[dict]:
    from cosmic_ray.work_db import WorkDB, use_db

    target = TARGETS[index]
    lines = (work / target.path).read_text().splitlines()
    ranges = function_lines(work / target.path, target.functions)
    found = []
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            if result.worker_outcome == "skipped":
                continue
            mutation = item.mutations[0]
            line = mutation.start_pos[0]
            output = result.output or ""
            if result.worker_outcome in ("exception", "abnormal") or result.test_outcome == "incompetent" \
                    or f"{OUTCOME} incompetent" in output:
                outcome = "incompetent"
            elif output == "timeout":
                outcome = "timeout"
            elif result.test_outcome == "survived":
                outcome = "survived"
            else:
                outcome = "killed"
            source = lines[line - 1].strip()
            entry = {"path": target.path, "line": line, "function": function_at(ranges, line),
                     "operator": mutation.operator_name.removeprefix("core/"), "source": source,
                     "outcome": outcome, "diff": [d for d in (result.diff or "").splitlines()
                                                  if d[:1] in "+-" and not d.startswith(("+++", "---"))]}
            if outcome == "survived":
                reason = equivalent_reason(entry)
                if reason:
                    entry.update(outcome="equivalent", reason=reason)
            found.append(entry)
    return found


def equivalent_reason(entry: dict) -> str | None:
    mutated = next((d[1:].strip() for d in entry["diff"] if d.startswith("+")), "")
    for path, function, operator, source, reason in EQUIVALENT:
        written, _, becomes = source.partition(" => ")
        if (path, function, operator, written) == (entry["path"], entry["function"], entry["operator"],
                                                   entry["source"]) and becomes in ("", mutated):
            return reason
    return None


COLUMNS = ("killed", "survived", "equivalent", "timeout", "incompetent")


def report(results: dict[str, list[dict]], seconds: dict[str, float]) -> int:
    width = max(len(path) for path in results)
    print("\n" + "module".ljust(width) + "  mutants  " + "  ".join(c.rjust(9) for c in COLUMNS) + "   time")
    totals = dict.fromkeys(COLUMNS, 0)
    for path, found in results.items():
        counts = {c: sum(1 for e in found if e["outcome"] == c) for c in COLUMNS}
        for c in COLUMNS:
            totals[c] += counts[c]
        print(path.ljust(width) + f"  {len(found):7d}  " + "  ".join(f"{counts[c]:9d}" for c in COLUMNS)
              + f"  {seconds[path]:5.0f}s")
    print("all".ljust(width) + f"  {sum(totals.values()):7d}  " + "  ".join(f"{totals[c]:9d}" for c in COLUMNS))
    for kind in ("survived", "equivalent", "incompetent"):
        listed = [e for found in results.values() for e in found if e["outcome"] == kind]
        if listed:
            print(f"\n{kind}:")
        for e in listed:
            print(f"  {e['path']}:{e['line']} ({e['function']}) {e['operator']}: {e['source']}")
            for d in e["diff"]:
                print(f"      {d.strip()}")
            if e.get("reason"):
                print(f"      equivalent: {e['reason']}")
    return 1 if totals["survived"] else 0


def rows(only: str | None) -> list[int]:
    if not only:
        return list(range(len(TARGETS)))
    wanted = {name.strip() for name in only.split(",") if name.strip()}
    order = [name.strip() for name in only.split(",") if name.strip()]
    chosen = sorted((i for i, t in enumerate(TARGETS) if t.path in wanted), key=lambda i: order.index(TARGETS[i].path))
    unknown = wanted - {TARGETS[i].path for i in chosen}
    if unknown:
        sys.exit(f"scripts/mutate.py: no row for {', '.join(sorted(unknown))} in TARGETS")
    return chosen


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", help="the rows to run, by module path (comma-separated)")
    parser.add_argument("--list", action="store_true", help="list the rows and their mutants, run nothing")
    parser.add_argument("--keep", action="store_true", help="keep the temporary copy (its sessions, for cr-report)")
    parser.add_argument("--json", type=Path, help="also write every mutant's outcome to this file")
    parser.add_argument("--run-tests", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.run_tests is not None:
        return run_tests(args.run_tests)

    started = time.monotonic()
    work = Path(tempfile.mkdtemp(prefix="mutate-"))
    try:
        copy_tree(work)
        env = environment(work)
        results, seconds = {}, {}
        if not args.list:
            subprocess.run([sys.executable, "-c", TEMPLATE_SCRIPT, env["MUTATE_DB_TEMPLATE"]], cwd=work, env=env,
                           check=True)
        for index in rows(args.only):
            target = TARGETS[index]
            begun = time.monotonic()
            if args.list:
                _, session = init_session(work, index, 60, env)
                from cosmic_ray.work_db import WorkDB, use_db
                with use_db(str(session), WorkDB.Mode.open) as db:
                    count = sum(1 for _ in db.pending_work_items)
                lines = function_lines(work / target.path, target.functions)
                print(f"{target.path}: {count} mutants in " + ", ".join(
                    f"{name} {first}-{last}" for name, (first, last) in lines.items()))
                print("    tests: " + " ".join(target.tests))
                continue
            print(f"\n== {target.path}: the tests unmutated", flush=True)
            clean = subprocess.run([sys.executable, str(work / "scripts" / "mutate.py"), "--run-tests", str(index)],
                                   cwd=work, env=env, capture_output=True, text=True)
            if clean.returncode != 0:
                print(clean.stdout[-5000:])
                sys.exit(f"scripts/mutate.py: the tests of {target.path} fail unmutated: fix them first")
            timeout = 3 * (time.monotonic() - begun) + 30
            config, session = init_session(work, index, timeout, env)
            print(f"== {target.path}: mutating (a test run at most {timeout:.0f} s)", flush=True)
            subprocess.run([sys.executable, "-m", "cosmic_ray.cli", "exec", str(config), str(session)], cwd=work,
                           env=env, check=True)
            found = outcomes(work, index, session)
            results.setdefault(target.path, []).extend(found)
            seconds[target.path] = seconds.get(target.path, 0) + time.monotonic() - begun
            print(f"== {target.path}: " + ", ".join(
                f"{sum(1 for e in found if e['outcome'] == c)} {c}" for c in COLUMNS), flush=True)
        if args.list:
            return 0
        status = report(results, seconds)
        if args.json:
            args.json.write_text(json.dumps(results, indent=1))
        print(f"\nmake mutate took {time.monotonic() - started:.0f} s")
        return status
    finally:
        if args.keep:
            print(f"the copy and its sessions: {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
