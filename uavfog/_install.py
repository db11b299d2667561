"""Is this uavfog whole? Its three sibling packages must be its own (docs/interface.md "Install").

``formulations``, ``heuristics`` and ``compare`` are generic names: another distribution
may install a package of the same name, overwrite uavfog's files, or leave a folder behind
that Python takes for a namespace package. ``install_problem`` finds the package each name
resolves to *without importing it* and returns one line naming what is wrong and the fix,
or None:

- the name resolves to a folder without ``__init__.py`` (left over from an earlier install);
- it resolves to a file outside this uavfog's folder (a package earlier on ``sys.path``);
- it is this uavfog's file, but its content is not the one uavfog's install recorded (its
  RECORD hash): another distribution overwrote it.

The distribution owning a foreign file is looked up only then (``importlib.metadata``:
the distribution whose RECORD lists it), so a sound install pays a few ``stat`` calls.
This module imports nothing of uavfog's.
"""

from __future__ import annotations

import base64
import hashlib
import importlib.metadata
import importlib.util
import sys
from pathlib import Path

PACKAGES = ("formulations", "heuristics", "compare")
DISTRIBUTION = "uavfog"
ROOT = Path(__file__).resolve().parent.parent


class InstallError(ImportError):
    """uavfog cannot run as installed; the message is one line with the fix."""


def install_problem() -> str | None:
    """One line describing the first broken sibling package, or None (module doc)."""
    recorded = _recorded_hashes()
    for name in PACKAGES:
        problem = _package_problem(name, recorded)
        if problem:
            return problem
    return None


def require_sound_install() -> None:
    """Raise ``InstallError`` if ``install_problem`` finds one; an uncaught one prints as a
    single line (``uavfog: error: ...``) instead of a traceback."""
    problem = install_problem()
    if problem:
        _one_line_if_uncaught()
        raise InstallError(problem)


def _package_problem(name: str, recorded: dict[str, str] | None) -> str | None:
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        spec = None
    reinstall = f"pip install --force-reinstall {DISTRIBUTION}"
    if spec is None:
        return f"package {name} is missing: reinstall uavfog ({reinstall})"
    if spec.origin is None or not spec.has_location:
        folder = next(iter(spec.submodule_search_locations or ()), "?")
        return (f"package {name} resolves to {folder}, a folder without __init__.py (left over from an earlier "
                f"install or another package): delete that folder, then {reinstall}")
    origin = Path(spec.origin).resolve()
    expected = ROOT / name / "__init__.py"
    if origin != expected:
        return _foreign(name, origin, f"not uavfog's {expected}", reinstall)
    relative = f"{name}/__init__.py"
    if recorded and relative in recorded and recorded[relative] != _hash(origin):
        return _foreign(name, origin, "overwritten after uavfog was installed", reinstall)
    return None


def _foreign(name: str, origin: Path, why: str, reinstall: str) -> str:
    owner = _owner(name, origin)
    if owner is None:
        return (f"package {name} resolves to {origin} ({why}): rename or remove that {name} folder, "
                f"or run from another directory")
    return (f"package {name} resolves to {origin} ({why}), installed by the distribution {owner!r}: "
            f"pip uninstall {owner}, then {reinstall}")


def _recorded_hashes() -> dict[str, str] | None:
    """``{relative path: sha256}`` of uavfog's RECORD when this uavfog is an installed copy of
    its files (not a source tree or an editable install, whose RECORD lists no sources)."""
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return None
    hashes = {str(f): f.hash.value for f in dist.files or () if f.hash is not None and f.hash.mode == "sha256"}
    if "uavfog/__init__.py" not in hashes or Path(dist.locate_file("uavfog/__init__.py")).resolve() != ROOT / "uavfog" / "__init__.py":
        return None
    return hashes


def _owner(name: str, origin: Path) -> str | None:
    """The distribution whose RECORD lists ``origin`` with its current content, else None."""
    digest = _hash(origin)
    for dist_name in importlib.metadata.packages_distributions().get(name, ()):
        try:
            dist = importlib.metadata.distribution(dist_name)
        except importlib.metadata.PackageNotFoundError:
            continue
        for f in dist.files or ():
            if Path(dist.locate_file(f)).resolve() == origin and (f.hash is None or f.hash.value == digest):
                return dist.metadata["Name"] or dist_name
    return None


def _hash(path: Path) -> str:
    """A RECORD hash: urlsafe base64 of the sha256, without padding."""
    try:
        digest = hashlib.sha256(path.read_bytes()).digest()
    except OSError:
        return ""
    return base64.urlsafe_b64encode(digest).rstrip(b"=").decode()


def _one_line_if_uncaught() -> None:
    """Print an uncaught ``InstallError`` as ``uavfog: error: ...`` (other exceptions as before)."""
    previous = sys.excepthook

    def hook(kind, exc, tb):
        if isinstance(exc, InstallError):
            print(f"uavfog: error: {exc}", file=sys.stderr)
        else:
            previous(kind, exc, tb)

    sys.excepthook = hook
