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
        ("p1_pa,p2_pa,p4_pa,p_atm_pa,phi_deg,delta_mm\n1,2,3,4,5,6\n",
         r"header: pressure columns p1_pa, p2_pa, p4_pa are not p1_pa..p4_pa: missing p3_pa$"),
        ("p1_pa,p2_pa,p_atm_pa,phi_deg,delta_mm\n1,2,4,5,6\n",
         r"header: 2 pressure columns \(p1_pa, p2_pa\); a cup has 3..8 chambers$"),
        (",".join(f"p{k}_pa" for k in range(1, 10)) + ",p_atm_pa,phi_deg,delta_mm\n"
         + ",".join(["1"] * 12) + "\n", r"header: 9 pressure columns .*a cup has 3..8"),
        ("p0_pa,p1_pa,p2_pa,p3_pa,p_atm_pa,phi_deg,delta_mm\n1,2,3,4,5,6,7\n",
         r"pressure column 'p0_pa': chambers are numbered p1_pa"),
        ("p01_pa,p2_pa,p3_pa,p_atm_pa,phi_deg,delta_mm\n1,2,3,4,5,6\n",
         r"pressure column 'p01_pa'"),
        ("p_atm_pa,phi_deg,delta_mm\n4,5,6\n",
         r"missing columns p1_pa, p2_pa, p3_pa, p4_pa \(have"),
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


@pytest.mark.parametrize("n", [3, 6, 8])
def test_round_trip_n_chambers(tmp_path, n):
    rng = np.random.default_rng(n)
    p = np.round(rng.uniform(95000, 102000, (15, n)), 2)
    ds = Dataset(p, np.full(15, 101325.25), rng.integers(0, 72, 15) * 5.0,
                 rng.integers(7, 15, 15).astype(float), np.arange(15),
                 cup_id=np.arange(15) % 2)
    path = tmp_path / f"rt{n}.csv"
    sha = write_dataset(path, ds)
    head = path.read_text().splitlines()[0]
    assert head == ",".join([*(f"p{k}_pa" for k in range(1, n + 1)), "p_atm_pa", "phi_deg",
                             "delta_mm", "pose_id", "cup_id"])
    back = load_dataset(path)
    assert back.n_chambers == n and back.p.shape == (15, n)
    np.testing.assert_array_equal(back.p, ds.p)
    np.testing.assert_array_equal(back.gauge_pa, ds.p - 101325.25)
    np.testing.assert_array_equal(back.cup_id, ds.cup_id)
    assert back.sha256 == sha
    assert write_dataset(tmp_path / "again.csv", back) == sha  # written back byte for byte


def test_n_chamber_columns_any_order(tmp_path):
    # columns in any order, the pressures are chambers 1..3 in that order
    p = write(tmp_path, "phi_deg,p3_pa,p_atm_pa,p1_pa,delta_mm,p2_pa\n5,3,9,1,2,2\n")
    ds = load_dataset(p)
    np.testing.assert_array_equal(ds.p, [[1.0, 2.0, 3.0]])
    assert ds.n_chambers == 3


def test_four_chamber_file_written_as_before(tmp_path):
    # the writer's 4-chamber format, byte for byte (pressures and tare with 2 decimals)
    ds = Dataset(np.array([[1.0, 2.5, 3.25, 4.125]]), np.array([101325.0]),
                 np.array([45.0]), np.array([10.5]), np.array([3]))
    path = tmp_path / "four.csv"
    write_dataset(path, ds)
    assert path.read_bytes() == (b"p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa,phi_deg,delta_mm,pose_id\n"
                                 b"1.00,2.50,3.25,4.12,101325.00,45,10.5,3\n")
