"""Buttons with contact bounce; Rabbit Timer B quantization, watchdog and UART."""
import pytest

from emulator.chips.keypad import Keypad
from emulator.chips.rabbit import PERCLK_HZ, TimerB, Uart, Watchdog

OK = 4


def levels(pad, t0, t1, step=1e-4):
    n = int(round((t1 - t0) / step))
    return [pad.level(t0 + k * step) & OK for k in range(n)]


def test_a_press_bounces_then_settles():
    pad = Keypad(bounce_s=0.005, seed=3)
    pad.press(OK, 0.010, 0.100)
    during = levels(pad, 0.010, 0.015)
    assert 0 in during and OK in during                     # chatter
    assert set(levels(pad, 0.016, 0.109)) == {OK}           # held, settled
    assert set(levels(pad, 0.116, 0.2)) == {0}              # released, settled
    assert pad.level(0.005) == 0


def test_bounce_is_reproducible_for_a_seed():
    a, b, c = Keypad(seed=1), Keypad(seed=1), Keypad(seed=2)
    for pad in (a, b, c):
        pad.press(OK, 0.0, 0.05)
    assert levels(a, 0, 0.006) == levels(b, 0, 0.006) != levels(c, 0, 0.006)


def test_timer_b_quantizes_1000_hz():
    p = TimerB.configure(1000)
    # perclk/16 = 1.8432 MHz: 1843.2 counts a tick > 1024, so 2 matches of round(921.6) = 922
    assert (p.divider, p.matches, p.match_step) == (16, 2, 922)
    assert p.cycles == 16 * 2 * 922
    assert p.ns == round(2 * 922 / (PERCLK_HZ / 16) * 1e9) == 1_000_434


@pytest.mark.parametrize("rate", [50, 100, 500, 1000, 2000, 4000])
def test_timer_b_period_is_within_a_count_of_the_request(rate):
    p = TimerB.configure(rate)
    assert p.match_step <= 1024
    assert abs(p.seconds - 1 / rate) <= p.matches * p.divider / PERCLK_HZ


def test_watchdog_expires_without_kicks():
    wd = Watchdog()
    assert not wd.expired(100.0)                            # not started
    wd.start(0, now=1.0)                                    # 0.25 s
    wd.kick(1.2)
    assert not wd.expired(1.44) and wd.expired(1.45)


def test_uart_moves_bytes_at_the_baud_rate():
    u = Uart(baud=115200)
    u.host_send(b"x" * 5000)
    u.advance(0.1)
    assert len(u.read()) == 255 and u.overruns == 1152 - 255   # 11520 bytes/s, 255-byte buffer
    u.write(b"hello")
    u.advance(0.001)
    assert u.host_receive() == b"hello"
