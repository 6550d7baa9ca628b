"""simwire's codec against pymavlink itself: the same bytes out, the same messages in, on
randomised messages of every type it carries, both dialects the programs use; whatever is
not plain MAVLink 2 of a known message goes to pymavlink's parser."""

from __future__ import annotations

import math
import random
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega, common

import simwire

DIALECTS = {"common": common, "ardupilotmega": ardupilotmega}
NAMES = simwire.SIM_LINK_MESSAGES + ("HIL_STATE_QUATERNION", "STATUSTEXT", "PARAM_VALUE")
INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535), "int16_t": (-32768, 32767),
              "uint32_t": (0, 2 ** 32 - 1), "int32_t": (-2 ** 31, 2 ** 31 - 1),
              "uint64_t": (0, 2 ** 64 - 1), "int64_t": (-2 ** 63, 2 ** 63 - 1)}


def _value(rng: random.Random, ftype: str):
    if ftype == "float":
        r = rng.random()
        if r < 0.05:
            return math.nan
        if r < 0.15:
            return 0.0                                  # trailing zeros: MAVLink 2 trims them
        return struct.unpack("<f", struct.pack("<f", rng.uniform(-1e4, 1e4)))[0]
    if ftype == "double":
        return rng.uniform(-1e6, 1e6)
    lo, hi = INT_RANGES[ftype]
    return 0 if rng.random() < 0.1 else rng.randint(lo, hi)


def random_args(rng: random.Random, cls) -> list:
    args = []
    for i, _ in enumerate(cls.fieldnames):
        w = cls.orders[i]
        ftype = cls.fieldtypes[i]
        n = cls.array_lengths[w]
        if ftype == "char":
            size = n or 1
            args.append(bytes(rng.choice(b"abcXYZ_019") for _ in range(rng.randint(0, size))))
        elif n:
            args.append([_value(rng, ftype) for _ in range(n)])
        else:
            args.append(_value(rng, ftype))
    return args


def _same(a, b) -> bool:
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b)


def _messages_equal(ours, theirs) -> None:
    """The same class and every attribute equal: fields, header, buffers, CRC, pymavlink's own state."""
    assert type(ours) is type(theirs) and ours.get_type() == theirs.get_type()
    mine, reference = vars(ours), vars(theirs)
    assert mine.keys() == reference.keys()
    for name, value in reference.items():
        if name == "_header":
            assert vars(mine[name]) == vars(value)
        else:
            assert _same(mine[name], value) and type(mine[name]) is type(value), name


def _pymavlink_parse(mav, data: bytes) -> list:
    mav.buf, mav.buf_index = bytearray(), 0
    mav.expected_length, mav.have_prefix_error = common.HEADER_LEN_V1 + 2, False
    return mav.parse_buffer(data) or []


@pytest.mark.parametrize("dialect_name", sorted(DIALECTS))
def test_encode_gives_pymavlinks_bytes_on_random_messages(dialect_name):
    dialect = DIALECTS[dialect_name]
    rng = random.Random(14)
    mav = dialect.MAVLink(None, srcSystem=1, srcComponent=200)
    codec = simwire.Codec(mav, dialect, NAMES)
    for k in range(600):
        name = NAMES[k % len(NAMES)]
        mav.seq = rng.randint(0, 255)
        mav.srcSystem, mav.srcComponent = rng.randint(1, 255), rng.randint(0, 255)
        args = random_args(rng, codec.specs[name].cls)
        expected = getattr(mav, name.lower() + "_encode")(*args).pack(mav)
        assert codec.encode(name, *args) == expected, (name, args)
    # extension fields left out take their defaults, as in pymavlink's encoders
    args = random_args(rng, common.MAVLink_hil_sensor_message)[:-1]             # no ``id``
    assert codec.encode("HIL_SENSOR", *args) == mav.hil_sensor_encode(*args).pack(mav)


@pytest.mark.parametrize("dialect_name", sorted(DIALECTS))
def test_decode_gives_pymavlinks_messages_on_random_datagrams(dialect_name):
    dialect = DIALECTS[dialect_name]
    rng = random.Random(15)
    sender = dialect.MAVLink(None, srcSystem=1, srcComponent=200)
    ours_mav, ref_mav = dialect.MAVLink(None, 1, 1), dialect.MAVLink(None, 1, 1)
    ours_mav.robust_parsing = ref_mav.robust_parsing = True
    codec = simwire.Codec(ours_mav, dialect, NAMES)
    for _ in range(300):
        names = [rng.choice(NAMES) for _ in range(rng.randint(1, 4))]
        data = b"".join(getattr(sender, n.lower() + "_encode")(*random_args(rng, codec.specs[n].cls)).pack(sender)
                        for n in names)
        ours = codec.decode(data)
        assert ours is not None                       # all plain MAVLink 2 of known messages: the fast path
        theirs = _pymavlink_parse(ref_mav, data)
        assert [m.get_type() for m in ours] == names == [m.get_type() for m in theirs]
        for a, b in zip(ours, theirs, strict=True):
            _messages_equal(a, b)
    assert codec.fallbacks == 0


def test_what_is_not_plain_goes_to_pymavlinks_parser():
    """Corrupt, truncated, unknown or signed packets: the same outcome as pymavlink's (bad data counted there)."""
    rng = random.Random(16)
    sender = common.MAVLink(None, srcSystem=1, srcComponent=200)
    good = sender.hil_sensor_encode(*random_args(rng, common.MAVLink_hil_sensor_message)).pack(sender)
    heartbeat = sender.heartbeat_encode(1, 2, 3, 4, 5).pack(sender)        # not one of the codec's messages
    corrupt = bytearray(good)
    corrupt[20] ^= 0x55
    signer = common.MAVLink(None, srcSystem=1, srcComponent=200)
    signer.signing.secret_key, signer.signing.sign_outgoing, signer.signing.link_id = bytes(32), True, 0
    signed = signer.hil_sensor_encode(*random_args(rng, common.MAVLink_hil_sensor_message)).pack(signer)
    cases = [bytes(corrupt), good[:-3], good + heartbeat, b"\x00garbage" + good, signed, good + good[:5]]
    for data in cases:
        mav, ref = common.MAVLink(None, 1, 1), common.MAVLink(None, 1, 1)
        mav.robust_parsing = ref.robust_parsing = True
        codec = simwire.Codec(mav, common, simwire.SIM_LINK_MESSAGES)
        assert codec.decode(data) is None
        ours, theirs = codec.parse(data), _pymavlink_parse(ref, data)
        assert codec.fallbacks == 1
        assert [m.get_type() for m in ours] == [m.get_type() for m in theirs]


def test_reference_mode_is_pymavlinks_own_path():
    rng = random.Random(17)
    mav = common.MAVLink(None, 1, 200)
    codec = simwire.Codec(mav, common, reference=True)
    args = random_args(rng, common.MAVLink_hil_actuator_controls_message)
    data = codec.encode("HIL_ACTUATOR_CONTROLS", *args)
    assert data == mav.hil_actuator_controls_encode(*args).pack(mav)
    assert [m.get_type() for m in codec.parse(data)] == ["HIL_ACTUATOR_CONTROLS"]
    assert codec.fallbacks == 1                       # every datagram went to pymavlink's parser


def test_crc_is_mavlinks():
    from pymavlink.generator.mavcrc import x25crc_slow

    rng = random.Random(18)
    for n in (0, 1, 7, 64, 255):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert simwire.crc_x25(data) == x25crc_slow(data).crc
