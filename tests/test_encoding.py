"""EstimateEncoder: output frames decode back to the estimate, with E2E protection."""

from __future__ import annotations

import cantools
import e2e
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mu_can.decoding import OUTPUT_DBC, REFERENCE_DBC, DbcError, load_layout
from mu_can.decoding.database import database_layout
from mu_can.encoding import EstimateEncoder
from mu_can.estimator.status import Status

DB = cantools.database.load_file(OUTPUT_DBC)
LAYOUT = database_layout(DB)
DATA_IDS = {0x6A0: 0x0A60, 0x6A1: 0x0A61, 0x6A2: 0x0A62, 0x6A3: 0x0A63, 0x6A4: 0x0A64}
LEVELS = np.array([0.7, 0.5, 0.62, 0.04, 0.06, 0.05, 0.31])  # front, rear, road, stds, in use


def decode_all(frames):
    return [DB.decode_message(f.arbitration_id, f.data, decode_choices=False) for f in frames]


def test_frames_decode_back_to_the_estimate() -> None:
    encoder = EstimateEncoder(load_layout(REFERENCE_DBC, {}))
    mu = np.array([0.85, 0.9, 0.3, 1.2])
    std = np.array([0.05, 0.1, 0.5, 1.0])
    frames = encoder.encode(mu, std, 0b1_0000_0010, True, LEVELS)
    assert [(f.arbitration_id, f.is_extended_id) for f in frames] == list(encoder.frame_keys)
    assert encoder.frame_keys == tuple((i, False) for i in range(0x6A0, 0x6A5))
    assert encoder.cycle_time_s == pytest.approx(0.02)
    estimate, uncertainty, status, _, _ = decode_all(frames)
    np.testing.assert_allclose(
        [estimate[f"MU_{w}"] for w in ("FL", "FR", "RL", "RR")], mu, atol=0.0005
    )
    np.testing.assert_allclose(
        [uncertainty[f"MU_STD_{w}"] for w in ("FL", "FR", "RL", "RR")], std, atol=0.0005
    )
    assert status["MU_STATUS"] == 0b1_0000_0010
    assert estimate["MU_EST_VALID"] == uncertainty["MU_UNC_VALID"] == status["MU_STS_VALID"] == 1


def test_values_are_clipped_and_nan_is_sna() -> None:
    encoder = EstimateEncoder(LAYOUT)
    estimate, uncertainty, _ = decode_all(
        encoder.encode([3.0, -0.2, np.nan, 2.0], [10.0, 0.0, np.nan, -1.0], 0, True, LEVELS)
    )[:3]
    assert (estimate["MU_FL"], estimate["MU_FR"], estimate["MU_RR"]) == (2.0, 0.0, 2.0)
    assert round(estimate["MU_RL"] / 0.001) == 4095
    assert (uncertainty["MU_STD_FL"], uncertainty["MU_STD_RR"]) == (4.0, 0.0)
    assert round(uncertainty["MU_STD_RL"] / 0.001) == 4095


def test_counters_and_crc() -> None:
    encoder = EstimateEncoder(LAYOUT)
    for step in range(40):
        frames = encoder.encode(np.full(4, 0.5), np.full(4, 0.1), step, True, LEVELS)
        for f in frames:
            assert f.data[1] & 0x0F == step % 15  # Profile 1 counts 0..14
            assert e2e.p01.e2e_p01_check(bytearray(f.data), DATA_IDS[f.arbitration_id])
            wrong_id = DATA_IDS[f.arbitration_id] ^ 0x0100
            assert not e2e.p01.e2e_p01_check(bytearray(f.data), wrong_id)


def test_last_frame_marked_invalid() -> None:
    frames = EstimateEncoder(LAYOUT).encode(np.full(4, 0.5), np.full(4, 0.1), 0, False, LEVELS)
    assert len(frames) == 5
    for decoded in decode_all(frames):
        assert [v for k, v in decoded.items() if k.endswith("_VALID")] == [0]


def test_argument_errors() -> None:
    encoder = EstimateEncoder(LAYOUT)
    with pytest.raises(ValueError, match="shape"):
        encoder.encode(np.zeros(3), np.zeros(4), 0, True, LEVELS)
    with pytest.raises(ValueError, match="levels must have shape"):
        encoder.encode(np.zeros(4), np.zeros(4), 0, True, LEVELS[:6])
    with pytest.raises(ValueError, match="32 bits"):
        encoder.encode(np.zeros(4), np.zeros(4), 1 << 32, True, LEVELS)


def test_database_without_output_messages() -> None:
    with pytest.raises(DbcError, match="no message MU_ESTIMATE"):
        EstimateEncoder(database_layout(cantools.database.load_file(REFERENCE_DBC)))


@given(
    st.lists(st.floats(-1.0, 3.0), min_size=4, max_size=4),
    st.lists(st.floats(0.0, 5.0), min_size=4, max_size=4),
    st.integers(0, 0xFFFF_FFFF),
)
def test_round_trip_within_scaling(mu, std, status) -> None:
    frames = EstimateEncoder(LAYOUT).encode(mu, std, status, True, LEVELS)
    estimate, uncertainty, sts, _, _ = decode_all(frames)
    got_mu = [estimate[f"MU_{w}"] for w in ("FL", "FR", "RL", "RR")]
    got_std = [uncertainty[f"MU_STD_{w}"] for w in ("FL", "FR", "RL", "RR")]
    np.testing.assert_allclose(got_mu, np.clip(mu, 0.0, 2.0), atol=0.0005 + 1e-12)
    np.testing.assert_allclose(got_std, np.clip(std, 0.0, 4.0), atol=0.0005 + 1e-12)
    assert sts["MU_STATUS"] == status


def test_the_levels_frames_decode_as_a_consumer_reads_them() -> None:
    # a consumer with only the output DBC: decode by ID, read the signals by name
    frames = EstimateEncoder(LAYOUT).encode(np.full(4, 0.5), np.full(4, 0.1), 0, True, LEVELS)
    by_name = {DB.get_message_by_frame_id(f.arbitration_id).name: f for f in frames}
    levels = DB.decode_message("MU_LEVELS", by_name["MU_LEVELS"].data)
    spread = DB.decode_message("MU_LEVELS_UNCERTAINTY", by_name["MU_LEVELS_UNCERTAINTY"].data)
    got = [levels["MU_FRONT"], levels["MU_REAR"], levels["MU_ROAD"], spread["MU_STD_FRONT"],
           spread["MU_STD_REAR"], spread["MU_STD_ROAD"], levels["MU_IN_USE"]]
    np.testing.assert_allclose(got, LEVELS, atol=0.0005)
    assert levels["MU_LVL_VALID"] == "Valid" and spread["MU_LVU_VALID"] == "Valid"
    for name in ("MU_LEVELS", "MU_LEVELS_UNCERTAINTY"):
        data = bytearray(by_name[name].data)
        assert e2e.p01.e2e_p01_check(data, DATA_IDS[DB.get_message_by_name(name).frame_id])


def test_a_consumer_of_the_16_bit_status_still_reads_its_bits(tmp_path) -> None:
    # MU_STATUS grew from 16 to 32 bits (DLC 4 to 6) for ROAD_SLOPE: the old DBC's decoder
    # must still find bits 0-15 where they were
    old_text = OUTPUT_DBC.read_text(encoding="utf-8").replace(
        "BO_ 1698 MU_STATUS: 6 MU_CAN", "BO_ 1698 MU_STATUS: 4 MU_CAN").replace(
        "MU_STATUS : 16|32@1+ (1,0) [0|4294967295]", "MU_STATUS : 16|16@1+ (1,0) [0|65535]")
    old = cantools.database.load_string(old_text, strict=False)
    status = int(Status.ROAD_SLOPE | Status.SIGN_SUSPECT | Status.NOT_EXCITED_FL)
    frame = EstimateEncoder(LAYOUT).encode(np.zeros(4), np.zeros(4), status, True, LEVELS)[2]
    assert len(frame.data) == 6
    assert DB.decode_message(0x6A2, frame.data)["MU_STATUS"] == status
    assert old.decode_message(0x6A2, frame.data[:4])["MU_STATUS"] == status & 0xFFFF
