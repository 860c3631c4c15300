"""Dataset CSV: round trip and every validation error (file, row, column named)."""

import hashlib

import numpy as np
import pytest

from smartcup.dataset.table import Dataset, load_dataset, write_dataset
from smartcup.errors import DatasetError

HEADER = "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa,phi_deg,delta_mm"
GOOD = "101000.5,101100,101200,101300,101325,45,10"


def write(tmp_path, text, name="d.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_load_good_and_gauge(tmp_path):
    p = write(tmp_path, f"{HEADER},note\n{GOOD},x\n{GOOD.replace(',45,', ',0,')},y\n")
    ds = load_dataset(p)
    assert len(ds) == 2
    assert ds.p.shape == (2, 4) and ds.p_atm.shape == (2,)
    np.testing.assert_array_equal(ds.gauge_pa[0], [-324.5, -225.0, -125.0, -25.0])
    np.testing.assert_array_equal(ds.phi_deg, [45.0, 0.0])
    assert ds.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    assert ds.pose_id is None


def test_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    p = np.round(rng.uniform(95000, 102000, (20, 4)), 2)
    ds = Dataset(
        p,
        np.full(20, 101325.25),
        rng.integers(0, 72, 20) * 5.0,
        rng.integers(7, 15, 20).astype(float),
        np.arange(20),
    )
    path = tmp_path / "out" / "rt.csv"
    sha = write_dataset(path, ds)
    back = load_dataset(path)
    np.testing.assert_array_equal(back.p, ds.p)  # 2-decimal values round-trip exactly
    np.testing.assert_array_equal(back.phi_deg, ds.phi_deg)
    np.testing.assert_array_equal(back.pose_id, ds.pose_id)
    assert back.sha256 == sha


def test_predict_mode_labels_optional(tmp_path):
    p = write(tmp_path, "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa\n1,2,3,4,5\n")
    ds = load_dataset(p, require_labels=False)
    assert ds.phi_deg is None and ds.delta_mm is None
    with pytest.raises(DatasetError, match=r"missing columns phi_deg, delta_mm"):
        load_dataset(p)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", r"empty file"),
        ("   \n", r"empty file"),
        (HEADER + "\n", r"no data rows"),
        ("p1_pa,p2_pa,p3_pa,p_atm_pa,phi_deg,delta_mm\n1,2,3,4,5,6\n", r"missing column p4_pa"),
        (
            f"{HEADER}\n{GOOD}\n{GOOD}\n1,2,3,x,5,6,7\n",
            r"row 3 .*line 4.*column p4_pa: not a number",
        ),
        (f"{HEADER}\n{GOOD}\n1,2,3,,5,6,7\n", r"row 2 .*column p4_pa: not a number"),
        (f"{HEADER}\n1,2,nan,4,5,6,7\n", r"row 1 .*column p3_pa: 'nan' is not finite"),
        (f"{HEADER}\n1,2,3,4,5,inf,7\n", r"row 1 .*column phi_deg: 'inf' is not finite"),
        (f"{HEADER}\n1,2,3,4,172369.5,6,7\n", r"row 1 .*column p_atm_pa: pressure .* outside"),
        (f"{HEADER}\n-0.5,2,3,4,5,6,7\n", r"row 1 .*column p1_pa: pressure -0.5 Pa outside"),
        (f"{HEADER}\n{GOOD}\n1,2,3,4,5,360,7\n", r"row 2 .*column phi_deg: angle 360 deg outside"),
        (f"{HEADER}\n1,2,3,4,5,-1,7\n", r"row 1 .*column phi_deg: angle -1 deg"),
        (f"{HEADER}\n1,2,3,4,5,6,-7\n", r"row 1 .*column delta_mm: offset -7 mm is negative"),
        (f"{HEADER}\n1,2,3,4,5,6\n", r"row 1 .*6 cells, header has 7"),
        (f"{HEADER},p1_pa\n1,2,3,4,5,6,7,8\n", r"duplicate column 'p1_pa'"),
    ],
)
def test_validation_errors(tmp_path, text, pattern):
    p = write(tmp_path, text)
    with pytest.raises(DatasetError, match=pattern) as exc:
        load_dataset(p)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(str(p))


def test_boundaries_accepted(tmp_path):
    p = write(tmp_path, f"{HEADER}\n0,172369,0,0,101325,0,0\n1,1,1,1,1,359.999,14\n")
    ds = load_dataset(p)
    assert ds.p[0, 1] == 172369.0 and ds.phi_deg[1] == 359.999


def test_not_found_and_binary(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        load_dataset(tmp_path / "nope.csv")
    b = tmp_path / "b.csv"
    b.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DatasetError, match="not UTF-8"):
        load_dataset(b)
