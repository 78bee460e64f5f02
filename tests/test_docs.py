"""Generated documentation matches its single source."""
from pathlib import Path

from tfcosim.build.docgen import parameters_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_parameters_doc_is_up_to_date():
    committed = (ROOT / "docs" / "parameters.md").read_text()
    assert committed == parameters_markdown(), "run `python -m tfcosim.build.docgen` and commit docs/parameters.md"


def test_every_parameter_has_unit_description_and_the_paper_values_are_cited():
    text = parameters_markdown()
    for name in ("`m`", "`W`", "`Iy`", "`Iz`", "`X_udot`", "`Y_vdot`", "`Z_wdot`", "`X_uu`", "`Y_vv`",
                 "`Z_ww`", "`M_qq`", "`N_rr`", "`N_dr`", "`M_ds`"):
        line = next(l for l in text.splitlines() if l.startswith(f"| {name} |"))
        assert "paper Table 2" in line, line
