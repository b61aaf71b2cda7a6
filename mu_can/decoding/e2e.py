"""AUTOSAR E2E Profile 1 and 2: CRC and alive-counter checks on inputs, protection of outputs.

The per-frame path and the encoder take the CRCs from the ``autosar-e2e`` package (module
``e2e``), not from ``cantools.autosar.end_to_end``; the compiled replay path
(:mod:`~mu_can.decoding.frame_runs`) reimplements the two CRC-8s, with the library as its
oracle in the tests. Why that library: it implements Profile 1 (all four
data ID modes) and Profile 2 per the AUTOSAR E2E protocol specification in C and is tested
against the specification's examples; a check costs about 0.2 us. cantools' helpers cover only
Profiles 2 and 5 (no Profile 1, which most CAN ECUs use), run on the pure-Python ``crccheck``
(about 6 us per frame) and take data IDs from ARXML only.

Both profiles put the header in the first two bytes: the CRC in byte 0 and the counter in the
low nibble of byte 1, over the whole frame. Profile 1 (CRC-8 SAE J1850) includes a 16-bit data
ID (mode BOTH) and counts 0..14; Profile 2 (CRC-8H2F) includes the entry of a 16-byte data ID
list selected by the counter, and counts 0..15.

In a DBC the protection is declared by message attributes (see ``dbc/mu_can_output.dbc``)::

    BA_DEF_ BO_ "E2E_Profile" ENUM "NONE","P01","P02";
    BA_DEF_ BO_ "E2E_DataID" HEX 0 65535;          (Profile 1)
    BA_DEF_ BO_ "E2E_DataIDList" STRING ;          (Profile 2: 32 hex digits)

and :class:`E2ESettings` may override them per message (for vehicle DBCs that lack them).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum

import e2e

from mu_can.decoding.errors import E2EConfigError
from mu_can.decoding.layout import MessageLayout, SignalLayout

CRC_BITS = frozenset(range(0, 8))
"""Bits (``8 * byte + bit``, bit 0 the LSB) of the CRC: byte 0."""

COUNTER_BITS = frozenset(range(8, 12))
"""Bits of the alive counter: the low nibble of byte 1."""

CrcCheck = Callable[[bytearray], bool]


class E2EProfile(StrEnum):
    """The supported AUTOSAR E2E profiles."""

    NONE = "NONE"
    P01 = "P01"
    P02 = "P02"


@dataclass(frozen=True)
class E2EConfig:
    """The E2E protection of one message.

    Parameters
    ----------
    profile
        The AUTOSAR E2E profile, or NONE for an unprotected message.
    data_id
        Profile 1 data ID [16 bit], included in the CRC in mode BOTH.
    data_id_list
        Profile 2 data ID list, 16 bytes, the entry of the counter's value included in the CRC.
    """

    profile: E2EProfile
    data_id: int = 0
    data_id_list: bytes = b""

    def __post_init__(self) -> None:
        object.__setattr__(self, "profile", E2EProfile(self.profile))
        if self.profile is E2EProfile.P01 and not 0 <= self.data_id <= 0xFFFF:
            raise E2EConfigError(f"Profile 1 data ID must be 0..0xFFFF, not {self.data_id!r}")
        if self.profile is E2EProfile.P02 and len(self.data_id_list) != 16:
            raise E2EConfigError(
                f"Profile 2 data ID list must have 16 bytes, not {len(self.data_id_list)}"
            )

    @property
    def counter_modulus(self) -> int:
        """Number of distinct counter values: 15 for Profile 1 (0..14), 16 for Profile 2."""
        return 15 if self.profile is E2EProfile.P01 else 16


UNPROTECTED = E2EConfig(E2EProfile.NONE)


@dataclass(frozen=True)
class E2ESettings:
    """How received E2E protection is checked (the ``e2e:`` configuration section).

    Parameters
    ----------
    check_crc
        Reject frames whose CRC does not match.
    check_counter
        Reject frames whose alive counter repeats or jumps by more than ``max_delta_counter``.
    max_delta_counter
        Largest accepted counter step [frames]; 2 tolerates one lost frame.
    overrides
        Per message name, a protection replacing the DBC's attributes
        (``E2EConfig(E2EProfile.NONE)`` switches checks off for that message).
    """

    check_crc: bool = True
    check_counter: bool = True
    max_delta_counter: int = 2
    overrides: Mapping[str, E2EConfig] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 1 <= self.max_delta_counter <= 14:
            raise E2EConfigError(f"max_delta_counter must be 1..14, not {self.max_delta_counter!r}")


def message_e2e(
    message: MessageLayout, overrides: Mapping[str, E2EConfig] | None = None
) -> E2EConfig:
    """Return the E2E protection of ``message``: the override, else its DBC attributes.

    Raises
    ------
    E2EConfigError
        The attributes are malformed, or the frame has no CRC signal in byte 0 and counter
        signal in the low nibble of byte 1 as the profile requires.
    """
    config = (overrides or {}).get(message.name)
    if config is None:
        config = _from_attributes(message)
    if config.profile is not E2EProfile.NONE:
        if message.length < 2:
            raise E2EConfigError(f"message {message.name}: too short for an E2E header")
        header_signals(message)
    return config


def header_signals(message: MessageLayout) -> tuple[str, str]:
    """Return the names of the CRC and counter signals of an E2E protected message.

    Raises
    ------
    E2EConfigError
        There is no signal covering exactly byte 0, or exactly the low nibble of byte 1.
    """
    crc = counter = None
    for signal in message.signals:
        bits = signal_bits(signal)
        if bits == CRC_BITS:
            crc = signal.name
        elif bits == COUNTER_BITS:
            counter = signal.name
    if crc is None or counter is None:
        raise E2EConfigError(
            f"message {message.name} is E2E protected but lacks "
            + ("a CRC signal in byte 0" if crc is None else "")
            + (" and " if crc is None and counter is None else "")
            + ("a counter signal in the low nibble of byte 1" if counter is None else "")
        )
    return crc, counter


def signal_bits(signal: SignalLayout) -> frozenset[int]:
    """Return the bits a signal occupies, numbered ``8 * byte + bit`` (bit 0 the LSB)."""
    if signal.byte_order == "little_endian":
        return frozenset(range(signal.start, signal.start + signal.length))
    bits = set()
    position = signal.start  # Motorola: the MSB, walking down and into the next byte
    for _ in range(signal.length):
        bits.add(position)
        position = position + 15 if position % 8 == 0 else position - 1
    return frozenset(bits)


def crc_check(config: E2EConfig) -> CrcCheck:
    """Return a function telling whether a frame's CRC matches (whole frame protected).

    The library needs a writable buffer, so callers pass a preallocated bytearray. The data
    ID goes in by position: the library's keyword parsing costs more than its CRC.
    """
    if config.profile is E2EProfile.P01:
        p01_check, data_id = e2e.p01.e2e_p01_check, config.data_id

        def check_p01(data: bytearray) -> bool:
            return p01_check(data, data_id)

        return check_p01
    if config.profile is E2EProfile.P02:
        p02_check, data_id_list = e2e.p02.e2e_p02_check, config.data_id_list

        def check_p02(data: bytearray) -> bool:
            return p02_check(data, data_id_list)

        return check_p02
    raise E2EConfigError("an unprotected message has no CRC")


def counter_of(data: bytes | bytearray) -> int:
    """Return the alive counter of a frame (low nibble of byte 1, both profiles)."""
    return data[1] & 0x0F


def protect(config: E2EConfig, frame: bytearray, counter: int) -> None:
    """Write ``counter`` and the CRC into ``frame`` in place (whole frame protected)."""
    frame[1] = (frame[1] & 0xF0) | (counter % config.counter_modulus)
    if config.profile is E2EProfile.P01:
        e2e.p01.e2e_p01_protect(frame, config.data_id, increment_counter=False)
    elif config.profile is E2EProfile.P02:
        e2e.p02.e2e_p02_protect(frame, config.data_id_list, increment_counter=False)


class CounterMonitor:
    """Check the alive counter of one received message.

    A repeated counter (delta 0) or a step larger than ``max_delta`` is rejected. After a jump
    the new value becomes the reference, so the next frame in sequence is accepted again. The
    first frame, and the first after a reception gap longer than ``resync_ns``, re-syncs and is
    accepted. A counter outside the profile's range is rejected.

    Parameters
    ----------
    modulus
        Number of counter values (15 for Profile 1, 16 for Profile 2).
    max_delta
        Largest accepted step [frames].
    resync_ns
        Reception gap after which the next counter is accepted unchecked [ns].
    """

    __slots__ = ("_modulus", "_max_delta", "_resync_ns", "_last", "_last_t_ns")

    def __init__(self, modulus: int, max_delta: int, resync_ns: int) -> None:
        self._modulus = modulus
        self._max_delta = max_delta
        self._resync_ns = resync_ns
        self._last = -1
        self._last_t_ns = 0

    def reset(self) -> None:
        """Forget the reference: the next frame re-syncs."""
        self._last = -1

    @property
    def reference(self) -> tuple[int, int]:
        """The last counter accepted (-1: none, the next frame re-syncs) and the time of the
        last frame checked [ns]: what a compiled check of a run of frames carries on from."""
        return self._last, self._last_t_ns

    @reference.setter
    def reference(self, value: tuple[int, int]) -> None:
        self._last, self._last_t_ns = value

    def accept(self, counter: int, t_ns: int) -> bool:
        """Tell whether a frame with ``counter`` received at ``t_ns`` [ns] is in sequence."""
        if counter >= self._modulus:
            return False
        gap_ns = t_ns - self._last_t_ns
        self._last_t_ns = t_ns
        if self._last < 0 or gap_ns > self._resync_ns:
            self._last = counter
            return True
        delta = (counter - self._last) % self._modulus
        if delta == 0:
            return False
        self._last = counter
        return delta <= self._max_delta


def _from_attributes(message: MessageLayout) -> E2EConfig:
    """Read ``E2E_Profile`` / ``E2E_DataID`` / ``E2E_DataIDList`` from a DBC message."""
    if message.e2e_profile is None:
        return UNPROTECTED
    try:
        profile = E2EProfile(str(message.e2e_profile).upper())
        if profile is E2EProfile.P01:
            if message.e2e_data_id is None:
                raise E2EConfigError("Profile 1 needs an E2E_DataID attribute")
            return E2EConfig(profile, data_id=int(message.e2e_data_id))
        if profile is E2EProfile.P02:
            if message.e2e_data_id_list is None:
                raise E2EConfigError("Profile 2 needs an E2E_DataIDList attribute")
            return E2EConfig(profile, data_id_list=bytes.fromhex(message.e2e_data_id_list))
    except E2EConfigError as error:
        raise E2EConfigError(f"message {message.name}: {error}") from None
    except ValueError:
        raise E2EConfigError(
            f"message {message.name}: E2E attributes malformed (E2E_Profile one of "
            f"{', '.join(p.value for p in E2EProfile)}; E2E_DataIDList 32 hex digits)"
        ) from None
    return UNPROTECTED
