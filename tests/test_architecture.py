"""The architecture as a checked contract (docs/ARCHITECTURE.md).

import-linter keeps the apps one-way and the core alone (``make lint``; here it
is shown to fail on a planted import), the services are the only code
that writes the database, and the numerical core's functions are short
enough to see whole.
"""

import ast
import pickle
import pkgutil
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
APPS = ("accounts", "audit", "calibration", "common", "config", "equipment", "reports")
WRITES = {"save", "create", "bulk_create", "get_or_create", "update_or_create", "delete", "update"}
# Modules that write besides the services, and why.
WRITERS = {
    "audit/log.py": "the audit log appends its own events (every service's event goes through it)",
    "accounts/tokens.py": "an API token found expired, or its owner logged out, is deleted where it is found",
    "calibration/management/commands/seed_lab.py": "bench data in bulk, thousands of rows at once (bench/)",
    "common/storage.py": "the file storage: files, not rows (the services call it, last in their transaction)",
    "common/once.py": "the once-tokens of forms, in the cache: not records of the lab",
    "accounts/throttling.py": "a rate counter, one atomic UPDATE per counted request: not a record of the lab",
    "reports/drafts.py": "drafts typeset ahead, and their 'in preparation' marks, in the cache: not records",
}
# The longest function of the numerical core, from its def line to its last line, docstring included (#32).
MAX_CORE_FUNCTION_LINES = 60


def parse(path: Path) -> ast.Module:
    """A module's syntax tree, parsed in a child Python: CPython 3.11 keeps one recursion counter for the AST
    of every thread (gh-106905), and a server thread of another test importing a module while this one parses
    can leave it unbalanced ("AST constructor recursion depth mismatch")."""
    done = subprocess.run([sys.executable, "-c", "import ast, pickle, sys; sys.stdout.buffer.write(pickle.dumps("
                           "ast.parse(open(sys.argv[1], encoding='utf-8').read(), sys.argv[1])))", str(path)],
                          capture_output=True, check=True, timeout=60)
    return pickle.loads(done.stdout)


def lint_imports(cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(Path(sys.executable).parent / "lint-imports"), "--no-cache"], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_the_contracts_are_kept():
    done = lint_imports(ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Contracts: 3 kept, 0 broken." in done.stdout


def test_a_planted_import_breaks_the_contracts(tmp_path):
    for app in APPS:
        shutil.copytree(ROOT / app, tmp_path / app, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "calibration" / "planted.py").write_text("from reports.models import Certificate  # noqa\n")
    (tmp_path / "calibration" / "reduction" / "planted.py").write_text("import django  # noqa\n")
    (tmp_path / "common" / "planted.py").write_text("from equipment.models import Calibrator  # noqa\n")
    (tmp_path / "accounts" / "planted.py").write_text("from equipment import models  # noqa\n")
    api = tmp_path / "calibration" / "api.py"
    api.write_text(api.read_text() + "\nfrom calibration.forms import MAX_FILES_PER_UPLOAD  # noqa\n")
    done = lint_imports(tmp_path)
    assert done.returncode == 1
    assert "Contracts: 0 kept, 3 broken." in done.stdout
    for planted in ("calibration.planted -> reports.models", "calibration.reduction.planted -> django",
                    "common.planted -> equipment.models", "accounts.planted -> equipment.models",
                    "calibration.api -> calibration.forms"):
        assert planted in done.stdout


def test_the_core_contract_names_every_other_module_of_calibration():
    contract = next(c for c in tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
                    ["contracts"] if c["id"] == "core-alone")
    siblings = {f"calibration.{m.name}" for m in pkgutil.iter_modules([str(ROOT / "calibration")])} - {
        "calibration.reduction"}
    assert siblings <= set(contract["forbidden_modules"])


def _writes(path: Path, root: Path = ROOT) -> list[str]:
    """``.save()``, ``.create()``, ... calls in a module; ``update`` only on a query (``objects``, ``filter``)."""
    found = []
    for node in ast.walk(parse(path)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in WRITES:
            receiver = ast.unparse(node.func.value)
            if node.func.attr == "update" and not any(w in receiver for w in ("objects", "filter(", "all(")):
                continue  # a dict, a set or a hash
            found.append(f"{path.relative_to(root)}:{node.lineno}: {ast.unparse(node.func)}()")
    return found


def test_only_the_services_write_the_database():
    writes = []
    for app in APPS:
        for path in sorted((ROOT / app).rglob("*.py")):
            relative = path.relative_to(ROOT).as_posix()
            if "/migrations/" in relative or path.name == "services.py" or "/services/" in relative \
                    or relative in WRITERS:
                continue
            writes += _writes(path)
    assert writes == []


def test_the_scan_finds_a_write(tmp_path):
    planted = tmp_path / "views.py"
    planted.write_text("def view(request, form, seen):\n    form.instance.save()\n    seen.update({1})\n"
                       "    Model.objects.filter().update(x=1)\n")
    assert _writes(planted, tmp_path) == ["views.py:2: form.instance.save()",
                                          "views.py:4: Model.objects.filter().update()"]


def test_the_records_app_keeps_at_most_15_top_level_modules():
    """A module or package of its own in calibration/, Django's own folders aside (issue #32)."""
    django_folders = {"management", "migrations", "templatetags", "demo"}
    modules = [m.name for m in pkgutil.iter_modules([str(ROOT / "calibration")]) if m.name not in django_folders]
    assert len(modules) <= 15, sorted(modules)


def test_every_api_view_that_changes_names_an_action_of_the_one_table():
    """Who may change what through the API is read from accounts.roles.ACTION_ROLES by the view's action, never
    listed on the view (a view naming no action takes no change)."""
    import django
    from django.urls import get_resolver

    from accounts.roles import ACTION_ROLES

    django.setup()
    views, stack = [], list(get_resolver().url_patterns)
    while stack:
        pattern = stack.pop()
        if hasattr(pattern, "url_patterns"):
            stack += pattern.url_patterns
        elif (cls := getattr(pattern.callback, "cls", None)) is not None:
            views.append(cls)
    from accounts.permissions import RolePermission

    changing = [cls for cls in views if {"post", "put", "patch", "delete"} & set(dir(cls))
                and RolePermission in getattr(cls, "permission_classes", ())]
    assert len(changing) >= 10
    assert not [cls.__name__ for cls in views if hasattr(cls, "write_roles")]
    unnamed = [cls.__name__ for cls in changing if getattr(cls, "write_action", None) not in ACTION_ROLES]
    assert unnamed == []


def _long_functions(package: Path, root: Path = ROOT) -> list[str]:
    """The functions and methods under ``package`` longer than MAX_CORE_FUNCTION_LINES."""
    found = []
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(parse(path)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_CORE_FUNCTION_LINES:
                    found.append(f"{path.relative_to(root)}:{node.lineno}: {node.name} ({length} lines)")
    return found


def test_no_function_of_the_core_is_over_60_lines():
    assert _long_functions(ROOT / "calibration" / "reduction") == []


def test_the_scan_finds_a_long_function(tmp_path):
    (tmp_path / "core").mkdir()
    (tmp_path / "core" / "long.py").write_text(
        "def short():\n    return 1\n\n\nclass Plate:\n    def long(self):\n" + "        x = 1\n" * 59
        + "        return x\n")
    assert _long_functions(tmp_path / "core", tmp_path) == ["core/long.py:6: long (61 lines)"]


SERVICE_MODULES = ("accounts/services.py", "calibration/services", "reports/services.py")


def _services() -> dict[str, ast.FunctionDef]:
    found = {}
    for where in SERVICE_MODULES:
        paths = sorted((ROOT / where).glob("*.py")) if (ROOT / where).is_dir() else [ROOT / where]
        for path in paths:
            found.update({n.name: n for n in parse(path).body if isinstance(n, ast.FunctionDef)})
    return found


def test_a_service_no_other_service_calls_opens_its_transaction_durable():
    """The outermost services commit on their own (zulip's actions): a caller cannot wrap one in a transaction
    of its own and roll it back after it has stored files and recorded its events; those that other services
    call join their caller's."""
    services = _services()
    called = {node.func.id if isinstance(node.func, ast.Name) else node.func.attr
              for function in services.values() for node in ast.walk(function)
              if isinstance(node, ast.Call) and isinstance(node.func, ast.Name | ast.Attribute)}
    opening = {name: [ast.unparse(item.context_expr) for node in ast.walk(function) if isinstance(node, ast.With)
                      for item in node.items if "transaction.atomic" in ast.unparse(item.context_expr)]
               for name, function in services.items() if not name.startswith("_")}
    outermost = {name: blocks for name, blocks in opening.items() if blocks and name not in called}
    assert len(outermost) >= 15
    assert [name for name, blocks in outermost.items() if blocks[0] != "transaction.atomic(durable=True)"] == []
    assert [name for name, blocks in opening.items() if name in called and "durable=True" in " ".join(blocks)] == []


def test_no_service_takes_a_request():
    """Services take clean values (docs/ARCHITECTURE.md): no parameter of a service, private or not, is a
    request, and none reads one's attributes; how a page checks a signing password is handed as a function."""
    services = _services()
    assert len(services) >= 30
    taking = [name for name, function in services.items()
              if any(arg.arg == "request" for arg in [*function.args.args, *function.args.kwonlyargs])]
    reading = [name for name, function in services.items() for node in ast.walk(function)
               if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "request"]
    assert taking == [] and reading == []


def test_the_map_names_every_app_and_module():
    """docs/ARCHITECTURE.md names each top-level module of every app, of the services and of the core."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    folders = [*APPS, "calibration/services", "calibration/reduction", "calibration/reduction/adjustment"]
    missing = [f"{folder}/{m.name}" for folder in folders for m in pkgutil.iter_modules([str(ROOT / folder)])
               if m.name not in {"migrations", "management", "templatetags", "demo", "settings"}
               and f"`{m.name}`" not in text and f"`{m.name}/`" not in text]
    assert missing == []
    assert all(f"**{app}/**" in text for app in APPS)
    assert len(text.splitlines()) <= 200
