"""Authenticated messages of a multi-process docking run (issue 15, item 9; decision 009).

Every message on the run's Zenoh keys is sealed by its sender and opened by its receiver:

``payload | sender u8 | seq u64 | tag (32 bytes)``, with
``tag = HMAC-SHA256(secret, DOMAIN | key | 0 | sender | seq | payload)`` over the full key expression, so a
message is bound to the key it was published on (a genuine negotiation message replayed as a report does not
verify). ``sender`` is the index of the vehicle (or :data:`COORDINATOR`) and must be the one party allowed to
publish on that key (:func:`sender_of`); ``seq`` counts up per key from 1, and a receiver refuses a number it
has already passed (a replayed genuine message). The secret is made by the coordinator for one run
(:func:`new_secret`) and handed to the agents inside the pickled configuration on their standard input: it
never appears on a command line or in an environment. A refused message is dropped as if it were lost and
counted by reason (:class:`RefusalCounter`).
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import struct
import sys
import threading
from collections.abc import Sequence

COORDINATOR = "coordinator"
"""The sender name of the coordinator (states and control)."""
SECRET_BYTES = 32
"""Length of a run's secret, bytes (the HMAC-SHA256 key)."""
TAG_BYTES = 32
"""Length of an HMAC-SHA256 tag, bytes."""
DOMAIN = b"murkit-dock-message-v1\0"
"""Prefix of every authenticated byte string (separates these tags from any other use of the secret)."""
_TRAILER = struct.Struct("<BQ")
TRAILER_BYTES = _TRAILER.size + TAG_BYTES
"""Bytes the seal adds to a payload: sender index, sequence number, tag."""

REASON_UNAUTHENTICATED = "unauthenticated"
"""Refusal: too short, or the tag does not verify (a stranger's message, or one altered on the way)."""
REASON_SENDER = "sender"
"""Refusal: the sender is not the party that publishes on the key."""
REASON_REPLAYED = "replayed"
"""Refusal: a sequence number the receiver has already passed on that key."""
REASON_SCHEMA = "schema"
"""Refusal: authentic, but not a well-formed message of its kind."""
REASON_BOUNDS = "bounds"
"""Refusal: authentic and well formed, but a value out of its bounds (``u_max``, sizes, sample numbers)."""


class Refused(ValueError):
    """A message that is not accepted; ``reason`` is one of the ``REASON_*`` constants."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


def new_secret() -> bytes:
    """A fresh per-run secret (:data:`SECRET_BYTES` from the operating system's CSPRNG)."""
    return secrets.token_bytes(SECRET_BYTES)


def derived_password(secret: bytes) -> str:
    """The password of the run's Zenoh user (hex), derived from the secret so the secret itself stays in memory."""
    return hmac.new(secret, b"murkit-dock-zenoh-usrpwd", hashlib.sha256).hexdigest()


def sender_of(relative_key: str) -> str:
    """The only party that publishes on a relative key of the run (key layout of the zenoh_transport module).

    ``state/<v>`` and ``control``: the coordinator; ``link/<from>/<to>``: ``from``; ``report/<v>``,
    ``status/<v>``, ``pong/<v>``: ``v``.

    Raises
    ------
    Refused
        For a key outside the layout.
    """
    parts = relative_key.split("/")
    if parts == ["control"] or (len(parts) == 2 and parts[0] == "state"):
        return COORDINATOR
    if len(parts) == 3 and parts[0] == "link":
        return parts[1]
    if len(parts) == 2 and parts[0] in ("report", "status", "pong"):
        return parts[1]
    raise Refused(REASON_SCHEMA, f"key {relative_key!r} is not one of the run's keys")


class MessageAuth:
    """Seal and open the messages of one party of a run (module docstring).

    Parameters
    ----------
    secret : bytes
        The run's secret (:func:`new_secret`).
    names : sequence of str
        The vehicles of the run, in scenario order (their indices go on the wire; the coordinator is last).
    me : str
        The party this instance seals for (a vehicle name or :data:`COORDINATOR`).
    """

    def __init__(self, secret: bytes, names: Sequence[str], me: str) -> None:
        if len(secret) < SECRET_BYTES:
            raise ValueError(f"the run's secret must have at least {SECRET_BYTES} bytes")
        self.parties = (*names, COORDINATOR)
        if me not in self.parties or len(self.parties) > 256:
            raise ValueError(f"{me!r} is not a party of the run (or more than 255 vehicles)")
        self._secret = bytes(secret)
        self._me = self.parties.index(me)
        self._sent: dict[str, int] = {}
        self._seen: dict[str, int] = {}
        self._lock = threading.Lock()

    def _tag(self, key: str, head: bytes, payload: bytes) -> bytes:
        mac = hmac.new(self._secret, DOMAIN, hashlib.sha256)
        mac.update(key.encode("utf-8") + b"\0")
        mac.update(head)
        mac.update(payload)
        return mac.digest()

    def seal(self, key: str, payload: bytes) -> bytes:
        """``payload`` with this party's sender index, the key's next sequence number and the tag appended."""
        with self._lock:
            seq = self._sent.get(key, 0) + 1
            self._sent[key] = seq
        head = _TRAILER.pack(self._me, seq)
        return payload + head + self._tag(key, head, payload)

    def open(self, key: str, data: bytes, relative_key: str) -> bytes:
        """The payload of a sealed message received on ``key`` (``relative_key`` under the run's prefix).

        Raises
        ------
        Refused
            When the message is too short, its tag does not verify, its sender does not publish on the key, or
            its sequence number was already passed (a replay).
        """
        if len(data) < TRAILER_BYTES:
            raise Refused(REASON_UNAUTHENTICATED, f"{len(data)} bytes, shorter than the seal")
        payload = data[:-TRAILER_BYTES]
        head = data[-TRAILER_BYTES:-TAG_BYTES]
        if not hmac.compare_digest(self._tag(key, head, payload), data[-TAG_BYTES:]):
            raise Refused(REASON_UNAUTHENTICATED, "the tag does not verify")
        index, seq = _TRAILER.unpack(head)
        expected = sender_of(relative_key)
        if index >= len(self.parties) or self.parties[index] != expected:
            raise Refused(REASON_SENDER, f"sender index {index} on a key only {expected!r} publishes on")
        with self._lock:
            if seq <= self._seen.get(key, 0):
                raise Refused(REASON_REPLAYED, f"sequence number {seq} already passed on {relative_key}")
            self._seen[key] = seq
        return payload


class RefusalCounter:
    """Refused messages counted by key kind and reason; the first refusal of each kind is written to stderr.

    Parameters
    ----------
    who : str
        Name in the log lines (``agent v1``, ``coordinator``).
    """

    def __init__(self, who: str) -> None:
        self.who = who
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()

    def add(self, relative_key: str, err: Refused) -> None:
        """Count one refusal of a message received on ``relative_key``."""
        kind = relative_key.split("/")[0]
        label = f"{kind}/{err.reason}"
        with self._lock:
            n = self._counts.get(label, 0) + 1
            self._counts[label] = n
        if n == 1:  # one line per kind of refusal: a flood must not fill the log
            sys.stderr.write(
                f"{self.who}: refused a message on {relative_key} ({err}); counting further ones\n"
            )
            sys.stderr.flush()

    def counts(self) -> dict[str, int]:
        """``{"<key kind>/<reason>": count}`` so far (a copy)."""
        with self._lock:
            return dict(self._counts)

    @property
    def total(self) -> int:
        """Messages refused so far."""
        with self._lock:
            return sum(self._counts.values())
