"""Our integer core as a bench implementation: the C core + the model's header.

The sources are exactly the firmware's (``firmware/lib/smartcup/src/*.c`` and ``*.S``) with
the headers that ``smartcup export --header`` and ``--dsp-header`` write for the model
(``smartcup.codegen.render``), so the figures are those of the firmware build.
Measured functions: ``uint16_t sc_eq1_predict(const int32_t g[4], uint32_t
deadband)`` and ``uint16_t sc_mlp_predict(const int32_t g[4])``.

Kernel variants: ``opt`` = the firmware's default, the optimised kernels of
``sc_kernels_*.c`` and the ``*.S`` files for the target (selected by ``sc_kernels.h``);
``ref`` = the plain reference kernels (``-DSC_USE_REF_KERNELS``).
"""

from __future__ import annotations

from smartcup.codegen.render import model_dsp_header, model_header
from smartcup.errors import SmartcupError
from smartcup.hil.bench.build import Source
from smartcup.hil.ccore import core_src_dir
from smartcup.model.modelfile import MLPModel


def core_sources(model: MLPModel) -> list[Source]:
    d = core_src_dir()
    files = sorted(d.glob("*.c")) + sorted(d.glob("*.S"))
    if not files:
        raise SmartcupError(f"no C core sources in {d}")
    srcs = [Source(f.name, f.read_text()) for f in files]
    srcs.append(Source("smartcup_model.h", model_header(model)))
    srcs.append(Source("smartcup_model_dsp.h", model_dsp_header(model)))
    return srcs


def kernel_defines(variant: str) -> tuple[str, ...]:
    """-D flags selecting the kernels of a variant (the optimised ones are the default)."""
    if variant == "ref":
        return ("SC_USE_REF_KERNELS",)
    if variant == "opt":
        return ()
    raise ValueError(variant)


def has_opt_kernels() -> bool:
    """True when the core selects target kernels (sc_mlp.c includes sc_kernels.h)."""
    mlp = core_src_dir() / "sc_mlp.c"
    return (core_src_dir() / "sc_kernels.h").exists() and "sc_kernels.h" in mlp.read_text()
