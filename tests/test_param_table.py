"""models/README.md's parameter table is the dataclasses' metadata (bha.twin.param_table), never stale."""

from __future__ import annotations

from bha import models
from bha.twin import param_table
from bha.twin.param_meta import rows
from bha.twin.twin_params import default_params


def test_readme_table_is_fresh() -> None:
    text = models.path("README.md").read_text()
    assert param_table.render(text) == text, "models/README.md is stale: run python -m bha.twin.param_table"


def test_every_parameter_has_unit_source_and_reason() -> None:
    table = param_table.table()
    for path, _, meta in rows(default_params()):
        assert meta["unit"] and meta["why"], path
        assert f"`{path}`" in table
        if meta["source"] == "assume":
            assert meta["lo"] is not None and meta["hi"] is not None, path
