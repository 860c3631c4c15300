"""The committed fuzz seed corpora are what firmware/fuzz/make_corpus.py writes from the
protocol spec today, byte for byte (so a layout change that breaks the generator, or
seeds no longer regenerable, fails here and not when someone next runs it)."""

from __future__ import annotations

import importlib.util

from smartcup.paths import firmware_dir


def test_committed_corpus_is_the_generators() -> None:
    path = firmware_dir() / "fuzz" / "make_corpus.py"
    spec = importlib.util.spec_from_file_location("make_corpus", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for target, corpus in (("fuzz_frame", mod.frame_corpus()),
                           ("fuzz_dispatch", mod.dispatch_corpus())):
        d = firmware_dir() / "fuzz" / "corpus" / target
        committed = {p.name: p.read_bytes() for p in d.iterdir()}
        assert committed == corpus, target
