"""Experiment commands write under out/ (and bags/) unless told to regenerate the docs."""

from __future__ import annotations

from pathlib import Path

import pytest

from slipctl.cli.main import build_parser
from slipctl.experiments.engine.outputs import Outputs

COMMANDS = ("fig2", "run", "table3", "fig7", "fig12", "noise", "compare", "sweep",
            "severity", "loop", "rovers")


@pytest.mark.parametrize("command", COMMANDS)
def test_defaults_leave_tracked_files_alone(command: str) -> None:
    args = build_parser().parse_args(["experiment", command])
    values = {k: v for k, v in vars(args).items() if isinstance(v, str)}
    # no default path points into the tracked docs/ (only --docs-dir, used with --write-docs)
    for key, value in values.items():
        if key != "docs_dir":
            assert not value.startswith("docs"), (command, key, value)
    if "out" in values:
        assert values["out"].startswith("out/"), values["out"]
    if "bags" in values:
        assert values["bags"].startswith("bags"), values["bags"]
    assert not getattr(args, "write_docs", False)


def test_reports_go_to_the_docs_only_when_asked(tmp_path: Path) -> None:
    plot = tmp_path / "out" / "p.png"
    plot.parent.mkdir()
    plot.write_bytes(b"png")
    docs = tmp_path / "docs"
    written = Outputs(tmp_path / "out").report("x", "sec", "## X\n\nbody", (plot,))
    assert written == [tmp_path / "out" / "x.md"] and not docs.exists()
    written = Outputs(tmp_path / "out", docs).report("x", "sec", "## X\n\nbody", (plot,))
    text = (docs / "results.md").read_text()
    assert "<!-- BEGIN sec -->\n## X\n\nbody\n<!-- END sec -->" in text
    assert (docs / "p.png").read_bytes() == b"png" and docs / "p.png" in written
    Outputs(tmp_path / "out", docs).benchmark("bench-x", "## B")
    assert "<!-- BEGIN bench-x -->" in (docs / "BENCHMARKS.md").read_text()
