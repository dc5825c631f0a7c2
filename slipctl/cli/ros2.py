"""A ``ros2`` front for environments without ros2cli (the pip-only ROS 2 wheels).

If the real ros2cli is importable it is used for everything.  Otherwise this
implements the subset slipctl's docs rely on, with ros2run's semantics:

* ``ros2 run [--prefix PREFIX] PACKAGE EXECUTABLE [ARGS...]``: the package prefix
  comes from the ament index (``share/ament_index/resource_index/packages/PACKAGE``
  under each AMENT_PREFIX_PATH entry, then ``sys.prefix``); the executable is
  looked up in ``PREFIX/lib/PACKAGE/`` (the colcon / ament layout), then among the
  console scripts the installed Python distribution PACKAGE declares (the layout
  ``pip install`` produces: scripts in ``bin/``, whatever setup.cfg says).
* ``ros2 pkg executables [PACKAGE]`` and ``ros2 pkg prefix PACKAGE``.

``ros2 pkg executables`` leaves out the command-line front ends a package installs
as console scripts (``slipctl`` and this ``ros2``): they are not ROS executables
(``ros2 run`` still finds them, as ros2run finds whatever is in ``lib/PACKAGE``).

Arguments after the executable are passed through untouched (``--ros-args ...``).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

INDEX = Path("share") / "ament_index" / "resource_index" / "packages"
#: Per package, its console scripts that are command-line front ends, not ROS
#: executables: slipctl's own tool and this ``ros2`` front (not listed).
FRONT_ENDS = {"slipctl": frozenset({"ros2", "slipctl"})}


class PackageNotFoundError(LookupError):
    """No ament index entry and no Python distribution of that name."""


@dataclass(frozen=True)
class Executable:
    """How to start one executable: a file to exec, or a console-script entry point."""

    name: str
    path: Path | None = None
    entry_point: metadata.EntryPoint | None = None


def prefixes() -> list[Path]:
    """Install prefixes to search, in ament order, then ``sys.prefix``."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if Path(sys.prefix) not in out:
        out.append(Path(sys.prefix))
    return out


def package_prefix(package: str) -> Path | None:
    """The first prefix whose ament index lists ``package``, else None."""
    for prefix in prefixes():
        if (prefix / INDEX / package).is_file():
            return prefix
    return None


def _distribution_scripts(package: str) -> dict[str, metadata.EntryPoint]:
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        return {}
    return {ep.name: ep for ep in dist.entry_points if ep.group == "console_scripts"}


def executables(package: str, prefix: Path | None = None) -> dict[str, Executable]:
    """All executables of ``package`` by name.

    Raises PackageNotFoundError when neither the ament index nor the Python
    distributions know the package.
    """
    found: dict[str, Executable] = {}
    pre = prefix or package_prefix(package)
    if pre is not None:
        lib = pre / "lib" / package
        if lib.is_dir():
            for f in sorted(lib.iterdir()):
                if f.is_file() and os.access(f, os.X_OK):
                    found[f.name] = Executable(f.name, path=f)
    scripts = _distribution_scripts(package) if prefix is None else {}
    bin_dir = Path(sys.prefix) / "bin"
    for name, ep in scripts.items():
        script = bin_dir / name
        if script.is_file() and os.access(script, os.X_OK):
            found.setdefault(name, Executable(name, path=script))
        else:
            found.setdefault(name, Executable(name, entry_point=ep))
    if pre is None and not scripts:
        raise PackageNotFoundError(f"Package '{package}' not found")
    return found


def listed_executables(package: str) -> list[str]:
    """What ``ros2 pkg executables PACKAGE`` lists: the executables, no front ends."""
    skip = FRONT_ENDS.get(package, frozenset())
    return sorted(name for name in executables(package) if name not in skip)


def run_executable(exe: Executable, args: Sequence[str]) -> int:
    """Run ``exe`` with ``args`` (exec for files; in-process for entry points)."""
    if exe.path is not None:
        os.execv(str(exe.path), [str(exe.path), *args])   # does not return
    assert exe.entry_point is not None
    func = exe.entry_point.load()
    sys.argv = [exe.name, *args]
    result = func()
    return int(result) if isinstance(result, int) else 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ros2",
        description="Minimal ros2 front (no ros2cli installed): 'run' and 'pkg' with "
                    "ros2cli's semantics. Install ros2cli to get every verb.")
    sub = p.add_subparsers(dest="verb", metavar="VERB", required=True)
    run = sub.add_parser("run", help="run a package-specific executable",
                         description="Run an executable of a package (ros2run semantics).")
    run.add_argument("--prefix", help="prefix command, e.g. 'gdb -ex run --args'")
    run.add_argument("package_name")
    run.add_argument("executable_name")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="passed to the executable")
    pkg = sub.add_parser("pkg", help="package information")
    psub = pkg.add_subparsers(dest="pkg_verb", metavar="PKG_VERB", required=True)
    ex = psub.add_parser("executables", help="list a package's executables")
    ex.add_argument("package_name", nargs="?", default="slipctl")
    pre = psub.add_parser("prefix", help="the prefix of a package")
    pre.add_argument("package_name")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ros2`` console script."""
    args_in = list(sys.argv[1:] if argv is None else argv)
    try:
        from ros2cli.cli import main as ros2cli_main
    except ImportError:
        pass
    else:   # the real thing is installed: defer to it entirely
        sys.argv = ["ros2", *args_in]
        return int(ros2cli_main() or 0)
    args = _parser().parse_args(args_in)
    try:
        if args.verb == "run":
            table = executables(args.package_name)
            exe = table.get(args.executable_name)
            if exe is None:
                print("No executable found", file=sys.stderr)
                return 1
            if args.prefix and exe.path is not None:
                cmd = [*shlex.split(args.prefix), str(exe.path), *args.argv]
                os.execvp(cmd[0], cmd)
            return run_executable(exe, args.argv)
        if args.pkg_verb == "executables":
            for name in listed_executables(args.package_name):
                print(f"{args.package_name} {name}")
            return 0
        pre = package_prefix(args.package_name)
        if pre is None:
            dist_scripts = _distribution_scripts(args.package_name)
            if not dist_scripts:
                raise PackageNotFoundError(f"Package '{args.package_name}' not found")
            pre = Path(sys.prefix)
        print(pre)
        return 0
    except PackageNotFoundError as exc:
        print(exc, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
