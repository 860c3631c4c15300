"""The peers' C sources for the same trained network: emlearn and our plain float C.

Both peers take the four gauge pressures in Pa as ``float`` and return the yaw in
degrees as ``float``; both apply the model's input standardisation the same
way, ``x_i = (g_i - mean_i) / std_i`` in float32, then run the network, then
``atan2f`` (sincos head). Entry points (what is counted):

- ``float bench_emlearn_mlp(const float *g_pa)``: standardisation, emlearn's
  generated network (``<prefix>_regress``, emlearn's "loadable" inference, the
  one it generates for an sklearn ``MLPRegressor``), ``atan2f``;
- ``float bench_floatc_mlp(const float *g_pa)``: ``scf_predict_deg`` of
  codegen/templates/float_mlp.h.j2.

Plus ``void bench_*_forward(const float *g_pa, float *out)`` (head outputs) for
the host correctness tests.

emlearn is fed through the model it converts from: our float32 weights are
loaded into an sklearn ``MLPRegressor`` (``coefs_`` = W transposed,
``intercepts_`` = b, ReLU hidden, identity output) and emlearn's MLP generator
is called on that estimator's layers exactly as ``emlearn.convert`` does (its
``convert`` would also compile a host test program in the current directory,
which the benchmark does not need). emlearn writes each weight with six
decimals (``{:.6f}``), which the correctness tolerance accounts for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.hil.bench.build import Source
from smartcup.model.modelfile import MLPModel

EMLEARN_PREFIX = "scpeer"

_ANGLE = """\
static float bench_deg(float y, float x)
{
    float d = atan2f(y, x) * 57.2957795f;
    if (d < 0.0f) {
        d += 360.0f;
    }
    if (d >= 360.0f) {
        d -= 360.0f;
    }
    return d;
}
"""


def _c_floats(values: np.ndarray) -> str:
    from smartcup.codegen.render_float import c_float

    return ", ".join(c_float(v) for v in np.asarray(values, dtype=np.float32).ravel())


def sklearn_mlp(model: MLPModel):
    """An sklearn MLPRegressor holding the model's float32 weights (no training)."""
    try:
        from sklearn.neural_network import MLPRegressor
    except ImportError as exc:  # pragma: no cover
        raise SmartcupError(
            "the emlearn peer needs scikit-learn: pip install 'smartcup[bench]'"
        ) from exc
    if model.head != "sincos":
        raise SmartcupError(f"the emlearn peer supports the sincos head, not {model.head!r}")
    est = MLPRegressor(hidden_layer_sizes=tuple(model.hidden), activation="relu")
    est.coefs_ = [np.asarray(w, dtype=np.float64).T.copy() for w, _ in model.layers]
    est.intercepts_ = [np.asarray(b, dtype=np.float64).copy() for _, b in model.layers]
    est.n_layers_ = len(model.layers) + 1
    est.n_outputs_ = model.outputs
    est.n_features_in_ = model.inputs
    est.out_activation_ = "identity"
    est.n_iter_ = 0
    return est


def emlearn_code(model: MLPModel) -> str:
    """emlearn's generated C for the model (loaded into sklearn first)."""
    try:
        from emlearn import net
    except ImportError as exc:  # pragma: no cover
        raise SmartcupError(
            "the emlearn peer needs emlearn: pip install 'smartcup[bench]'"
        ) from exc
    est = sklearn_mlp(model)
    # As emlearn.net.convert_sklearn_mlp reads an estimator:
    activations = [est.activation] * (len(est.coefs_) - 1) + [est.out_activation_]
    return net.c_generate_net_loadable(activations, est.coefs_, est.intercepts_, EMLEARN_PREFIX)


def emlearn_include_dir() -> Path:
    from emlearn import common

    return Path(common.get_include_dir())


def emlearn_sources(model: MLPModel) -> list[Source]:
    gen = emlearn_code(model)
    p = EMLEARN_PREFIX
    n_in, n_out = model.inputs, model.outputs
    wrapper = f"""\
/* smartcup bench: emlearn peer (generated network below, standardisation + atan2f here). */
#include <math.h>
#include <stdint.h>
{gen}

static const float bench_mean[{n_in}] = {{ {_c_floats(model.mean)} }};
static const float bench_std[{n_in}] = {{ {_c_floats(model.std)} }};

void bench_emlearn_forward(const float *g_pa, float *out)
{{
    float x[{n_in}];
    for (int i = 0; i < {n_in}; i++) {{
        x[i] = (g_pa[i] - bench_mean[i]) / bench_std[i];
    }}
    (void){p}_regress(x, {n_in}, out, {n_out});
}}

{_ANGLE}
float bench_emlearn_mlp(const float *g_pa)
{{
    float z[{n_out}];
    bench_emlearn_forward(g_pa, z);
    return bench_deg(z[1], z[0]);
}}
"""
    return [Source("peer_emlearn.c", wrapper, strict=False)]


def floatc_sources(model: MLPModel) -> list[Source]:
    from smartcup.codegen.render_float import render_float_header

    header = render_float_header(model, prefix="scf")
    wrapper = """\
/* smartcup bench: plain float C peer (codegen/templates/float_mlp.h.j2). */
#include "scf_model.h"

void bench_floatc_forward(const float *g_pa, float *out);
float bench_floatc_mlp(const float *g_pa);

void bench_floatc_forward(const float *g_pa, float *out)
{
    scf_forward(g_pa, out);
}

float bench_floatc_mlp(const float *g_pa)
{
    return scf_predict_deg(g_pa);
}
"""
    return [Source("scf_model.h", header), Source("peer_floatc.c", wrapper)]
