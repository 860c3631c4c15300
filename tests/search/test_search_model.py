"""The shipped search model: exportable to the integer path, and trained on the data
that ``smartcup train --task search`` draws."""

from __future__ import annotations

import json

import pytest

from smartcup.model.modelfile import load_model
from smartcup.paths import search_model_path


def test_search_model_has_an_integer_path():
    from smartcup.fixedpoint.quantize import quantize

    m = load_model(search_model_path())
    assert m.head == "sincos" and list(m.hidden) == [16, 32, 16]
    quantize(m)  # raises if the overflow proof fails


@pytest.mark.slow
def test_search_model_was_trained_on_the_documented_data():
    from smartcup.search.labels import search_dataset

    doc = json.loads(search_model_path().read_text())
    ds = search_dataset(50000, 5.0, seed=0, cup_seed=0)
    assert doc["data"] == {"sha256": ds.sha256, "name": ds.name, "samples": 50000}
    assert doc["seed"] == 0
