"""The per-link fault emulator and its round clock (issue 8, item 2), against hand-computed cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from murkit.docking.agents.link_faults import LinkEmulator, RoundClock
from murkit.docking.agents.network import LinkFaults

CLOCK = RoundClock(dt=0.05, round_period=0.05 / 3)
"""Shortened P7 timing: δt = 50 ms shared by L = 3 rounds."""
L = 3
TIME_TOL = 1e-12
"""s: the emulator adds and multiplies a handful of floats."""
DEADLINE_MARGIN = 1e-9
"""s: a message counts for a round when it arrives this much before the round's deadline (faults docstring)."""


def first_round_using(arrival: float) -> tuple[int, int]:
    """(k, r) of the first round whose deadline (k δt + (r+1) δt/L) the arrival is strictly before."""
    for k in range(1000):
        for r in range(L):
            if arrival < k * 0.05 + (r + 1) * 0.05 / 3 - DEADLINE_MARGIN:
                return k, r
    raise AssertionError("never")


def test_perfect_link_delivers_in_the_sending_round() -> None:
    """No fault: message (k, r) arrives when sent, s(k, r) = k δt + r δt/L, and is used in round (k, r): the
    in-process algorithm of spec 05."""
    em = LinkEmulator(LinkFaults(), CLOCK, 0, "v1", "v2")
    for k, r in [(0, 0), (3, 2), (17, 1)]:
        d = em.admit(k, r, 9312)
        assert not d.lost
        assert d.arrival == pytest.approx(k * 0.05 + r * 0.05 / 3, abs=TIME_TOL)
        assert first_round_using(d.arrival) == (k, r)


def test_latency_of_100_ms_is_six_rounds_or_two_samples() -> None:
    """100 ms at 50/3 ms per round: a message of round (k, r) arrives exactly at the deadline of round
    (k+2, r-1), which it therefore misses, and is first used in round (k+2, r): six rounds, two samples late."""
    em = LinkEmulator(LinkFaults(latency_s=0.1), CLOCK, 0, "v1", "v2")
    for k, r in [(0, 0), (5, 1), (9, 2)]:
        d = em.admit(k, r, 1000)
        assert d.arrival == pytest.approx(CLOCK.send_time(k, r) + 0.1, abs=TIME_TOL)
        assert first_round_using(d.arrival) == (k + 2, r)
        assert CLOCK.in_time(d.arrival, k + 2, r) and not CLOCK.in_time(d.arrival, k + 2, r - 1)


def test_bandwidth_queues_messages_behind_each_other() -> None:
    """1000-bit messages on a 100 kbit/s link take 10 ms each. Rounds are 16.7 ms apart, so each message
    leaves before the next: arrival = s + 10 ms. Three messages sent at the same instant (three samples
    admitted with round period 0) queue: 10, 20, 30 ms; with queue_limit 2 the third is dropped."""
    em = LinkEmulator(LinkFaults(bandwidth_bps=1e5), CLOCK, 0, "a", "b")
    for r in range(L):
        assert em.admit(0, r, 1000).arrival == pytest.approx(CLOCK.send_time(0, r) + 0.01, abs=TIME_TOL)
    burst = RoundClock(dt=1.0, round_period=0.0)
    em = LinkEmulator(LinkFaults(bandwidth_bps=1e5, latency_s=0.005), burst, 0, "a", "b")
    arrivals = [em.admit(0, r, 1000).arrival for r in range(3)]
    np.testing.assert_allclose(arrivals, [0.015, 0.025, 0.035], atol=TIME_TOL)
    em = LinkEmulator(LinkFaults(bandwidth_bps=1e5, queue_limit=2), burst, 0, "a", "b")
    out = [em.admit(0, r, 1000) for r in range(3)]
    assert [d.lost for d in out] == [False, False, True] and out[2].reason == "queue"
    assert em.counts["dropped"] == 1
    # once the link has drained, a message goes through again
    assert not em.admit(1, 0, 1000).lost


def test_loss_rate_matches_its_probability() -> None:
    """10 % loss over 20000 messages: the count lies within 5 standard deviations of the binomial mean
    (sqrt(20000·0.1·0.9) = 42.4); loss draws are independent of the other faults."""
    n, p = 20000, 0.1
    em = LinkEmulator(LinkFaults(loss=p, latency_s=0.1, jitter_s=0.01), CLOCK, 5, "v1", "v2")
    lost = sum(em.admit(k // L, k % L, 100).lost for k in range(n))
    assert abs(lost - n * p) <= 5 * math.sqrt(n * p * (1 - p))
    assert em.counts["lost"] == lost


def test_jitter_stays_within_its_band_and_reorder_lets_later_messages_overtake() -> None:
    """Jitter ±10 ms around 50 ms: every delay in [40, 60] ms, the band covered (min < 42, max > 58 over 3000
    messages). reorder = 1 with 100 ms extra delay: every message arrives after the next one is sent plus
    latency, i.e. later messages overtake it."""
    em = LinkEmulator(LinkFaults(latency_s=0.05, jitter_s=0.01), CLOCK, 1, "v1", "v2")
    delays = np.array([em.admit(k, 0, 10).arrival - CLOCK.send_time(k, 0) for k in range(3000)])
    assert delays.min() >= 0.04 - TIME_TOL and delays.max() <= 0.06 + TIME_TOL
    assert delays.min() < 0.042 and delays.max() > 0.058
    em = LinkEmulator(LinkFaults(latency_s=0.0, reorder=1.0, reorder_delay_s=0.1), CLOCK, 1, "v1", "v2")
    a0, a1 = em.admit(0, 0, 10).arrival, em.admit(0, 1, 10).arrival
    assert a0 == pytest.approx(0.1) and a1 == pytest.approx(0.1 + 0.05 / 3)
    half = LinkEmulator(LinkFaults(reorder=0.5, reorder_delay_s=0.1), CLOCK, 1, "v1", "v2")
    arrivals = [half.admit(k, r, 10).arrival for k in range(50) for r in range(L)]
    assert any(b < a for a, b in itertools.pairwise(arrivals))


def test_realisation_is_reproducible_and_per_link() -> None:
    """Same seed and link: identical arrivals and losses, even when the messages are admitted in another
    order (each message has its own seed); another link or seed gives another realisation."""
    f = LinkFaults(latency_s=0.05, jitter_s=0.02, loss=0.3)
    keys = [(k, r) for k in range(40) for r in range(L)]

    def realise(
        seed: int, a: str, b: str, order: list[tuple[int, int]]
    ) -> dict[tuple[int, int], tuple[float, bool]]:
        em = LinkEmulator(f, CLOCK, seed, a, b)
        return {(k, r): ((d := em.admit(k, r, 64)).arrival, d.lost) for k, r in order}

    base = realise(7, "v1", "v2", keys)
    assert realise(7, "v1", "v2", list(reversed(keys))) == base
    assert realise(7, "v2", "v1", keys) != base
    assert realise(8, "v1", "v2", keys) != base
