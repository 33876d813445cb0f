"""Agreement measured where the user looks (issue 16): `usdlight.render.compare` on images
whose figures are worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usdlight.render.compare import RELATIVE_ERROR_FLOOR, ImageError, errors_by_id, image_error


def _pair() -> tuple[np.ndarray, ...]:
    """A 2x2 image against its reference: pixel (0, 0) exact, (0, 1) off by 1 code value in
    green, (1, 0) off by 3 in blue and (1, 1) not covered by the preview."""
    ref = np.full((2, 2, 3), 100, np.uint8)
    img = ref.copy()
    img[0, 1, 1] = 101
    img[1, 0, 2] = 97
    img[1, 1] = 0  # uncovered: must not count
    ref_lin = np.full((2, 2, 3), 0.5)
    lin = ref_lin.copy()
    lin[0, 1, 1] = 0.51
    lin[1, 0, 2] = 0.47
    lin[1, 1] = 9.0
    covered = np.array([[True, True], [True, False]])
    ref_covered = np.ones((2, 2), bool)
    return img, ref, lin, ref_lin, covered, ref_covered


def test_image_error_by_hand() -> None:
    e = image_error(*_pair())
    assert e.pixels == 3
    assert e.max_lsb == 3.0
    assert e.mean_lsb == pytest.approx((0 + 1 + 3) / 3)
    assert e.frac_over_1lsb == pytest.approx(1 / 3)  # only the 3-LSB pixel is beyond 1
    assert e.frac_over_tol == pytest.approx(1 / 3)
    # 9 channel values, two of them off by 0.01 and 0.03
    assert e.rmse_linear == pytest.approx(math.sqrt((0.01**2 + 0.03**2) / 9))
    assert e.max_rel_linear == pytest.approx(0.03 / 0.5)
    assert e.to_dict() == {
        "max_lsb": 3.0,
        "mean_lsb": e.mean_lsb,
        "frac_over_1lsb": e.frac_over_1lsb,
        "rmse_linear": e.rmse_linear,
        "max_rel_linear": e.max_rel_linear,
    }


def test_tolerance_and_mask() -> None:
    e = image_error(*_pair(), tolerance_lsb=3)
    assert e.frac_over_tol == 0.0
    assert e.within_tol == 1.0
    assert e.frac_over_1lsb == pytest.approx(1 / 3)  # the CONTRACT key keeps its meaning
    one = image_error(*_pair(), mask=np.array([[False, True], [False, False]]))
    assert (one.pixels, one.max_lsb, one.frac_over_1lsb) == (1, 1.0, 0.0)


def test_nothing_common_is_nan_never_a_success() -> None:
    img, ref, lin, ref_lin, covered, _ = _pair()
    e = image_error(img, ref, lin, ref_lin, covered, np.zeros((2, 2), bool))
    assert e.pixels == 0
    assert all(math.isnan(v) for v in e.to_dict().values())
    assert math.isnan(e.within_1lsb)


def test_relative_error_floor_near_black() -> None:
    ref = np.zeros((1, 2, 3), np.uint8)
    ref_lin = np.array([[[0.0, 0.0, 0.0], [0.2, 0.2, 0.2]]])
    lin = ref_lin + 1e-4  # an invisible gap at black, 0.05 % at 0.2
    e = image_error(ref, ref, lin, ref_lin, np.ones((1, 2), bool), np.ones((1, 2), bool))
    assert e.max_rel_linear == pytest.approx(1e-4 / RELATIVE_ERROR_FLOOR)
    assert pytest.approx(3.035e-4, rel=1e-3) == RELATIVE_ERROR_FLOOR  # sRGB code 1 at black


def test_errors_by_id_is_image_error_on_a_mask() -> None:
    pair = _pair()
    ids = np.array([[0, 1], [1, -1]])
    per = errors_by_id(*pair, ids)
    assert sorted(per) == [0, 1]
    assert per[0] == image_error(*pair, mask=ids == 0)
    assert (per[0].pixels, per[0].max_lsb) == (1, 0.0)
    assert (per[1].pixels, per[1].max_lsb, per[1].mean_lsb) == (2, 3.0, 2.0)
    absent = errors_by_id(*pair, ids, ids=[7])[7]
    assert isinstance(absent, ImageError)
    assert absent.pixels == 0


def test_shapes_and_types_are_checked() -> None:
    img, ref, lin, ref_lin, covered, ref_covered = _pair()
    with pytest.raises(ValueError, match="uint8"):
        image_error(img.astype(np.float64), ref, lin, ref_lin, covered, ref_covered)
    with pytest.raises(ValueError, match="shape"):
        image_error(img[:1], ref, lin, ref_lin, covered, ref_covered)
