"""AT45DB642D against its datasheet: ID, status bits, buffers and pages, AND programming,
busy behaviour, persistence, wear counters and the sibling-rewrite rule."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from emulator.chips import at45db642d as df
from emulator.chips.at45db642d import AT45DB642D


def addr(page, byte=0, bits=11):
    a = (page << bits) | byte
    return bytes(((a >> 16) & 0xFF, (a >> 8) & 0xFF, a & 0xFF))


@pytest.fixture
def chip(tmp_path):
    return AT45DB642D(tmp_path)


def read_page(chip, page, n, now=10.0, byte=0):
    return chip.transaction(b"\xd2" + addr(page, byte) + bytes(4 + n), now)[8:]


def write_buffer(chip, buffer, data, now=0.0, byte=0):
    chip.transaction((b"\x84", b"\x87")[buffer] + addr(0, byte) + data, now)


def test_id_and_ready_status(chip):
    assert chip.transaction(b"\x9f" + bytes(4), 0.0)[1:4] == bytes((0x1F, 0x28, 0x00))
    # bit7 RDY, bit6 COMP 0, density 1111 in bits 5-2, protect 0, page size 0 (1056)
    assert chip.transaction(b"\xd7\x00\x00", 0.0)[1:] == bytes((0b1011_1100, 0b1011_1100))


def test_fresh_memory_is_erased(chip):
    assert read_page(chip, 4321, 1056) == b"\xff" * 1056


@settings(max_examples=25, deadline=None)
@given(old=st.binary(min_size=64, max_size=64), new=st.binary(min_size=64, max_size=64))
def test_program_with_erase_replaces_and_without_erase_ands(tmp_path_factory, old, new):
    chip = AT45DB642D(tmp_path_factory.mktemp("df"))
    write_buffer(chip, 0, old)
    chip.transaction(b"\x83" + addr(7), 0.0)             # buffer 1 → page 7 with erase
    assert read_page(chip, 7, 64) == old
    write_buffer(chip, 1, new, now=1.0)
    chip.transaction(b"\x89" + addr(7), 1.0)             # buffer 2 → page 7 without erase
    assert read_page(chip, 7, 64) == bytes(a & b for a, b in zip(old, new))


def test_busy_after_program_and_commands_while_busy(chip):
    write_buffer(chip, 0, b"abc")
    chip.transaction(b"\x83" + addr(1), 0.0)
    t_busy = 0.5 * df.T_PROGRAM_ERASE
    assert chip.transaction(b"\xd7\x00", t_busy)[1] & 0x80 == 0       # RDY low
    assert read_page(chip, 1, 3, now=t_busy) == b"\xff\xff\xff"         # ignored, SO high-Z
    assert chip.ignored_busy == 1
    write_buffer(chip, 1, b"xyz", now=t_busy)                           # the other buffer works
    assert chip.transaction(b"\xd6" + addr(0) + b"\x00" + bytes(3), t_busy)[5:] == b"xyz"
    write_buffer(chip, 0, b"!!!", now=t_busy)                           # the busy one does not
    assert chip.ignored_busy == 2
    done = 1.01 * df.T_PROGRAM_ERASE
    assert chip.transaction(b"\xd7\x00", done)[1] & 0x80
    assert read_page(chip, 1, 3, now=done) == b"abc"


def test_page_read_wraps_within_the_page_and_continuous_read_crosses_pages(chip):
    data = bytes(range(256)) * 4 + bytes(32)
    write_buffer(chip, 0, data)
    chip.transaction(b"\x83" + addr(5), 0.0)
    assert read_page(chip, 5, 4, byte=1054) == data[1054:] + data[:2]
    rx = chip.transaction(b"\x0b" + addr(5, 1054) + b"\x00" + bytes(4), 1.0)[5:]
    assert rx == data[1054:] + b"\xff\xff"                              # into page 6


def test_transfer_compare_and_erase_commands(chip):
    write_buffer(chip, 0, b"same")
    chip.transaction(b"\x83" + addr(9), 0.0)
    chip.transaction(b"\x60" + addr(9), 1.0)
    assert chip.transaction(b"\xd7\x00", 2.0)[1] & 0x40 == 0            # equal
    write_buffer(chip, 0, b"diff", now=2.0)
    chip.transaction(b"\x60" + addr(9), 2.0)
    assert chip.transaction(b"\xd7\x00", 3.0)[1] & 0x40                 # COMP set
    chip.transaction(b"\x55" + addr(9), 3.0)                             # page → buffer 2
    assert chip.transaction(b"\xd6" + addr(0) + b"\x00" + bytes(4), 4.0)[5:] == b"same"
    chip.transaction(b"\x81" + addr(9), 4.0)
    assert read_page(chip, 9, 4, now=5.0) == b"\xff" * 4
    chip.transaction(b"\x50" + addr(9), 5.0)                             # block of pages 8-15
    assert chip.erase_counts[8] == 1 and chip.erase_counts[9] == 3 and chip.erase_counts[16] == 0
    assert chip.busy_until == pytest.approx(5.0 + df.T_BLOCK_ERASE)


def test_persistence_across_a_restart(tmp_path):
    chip = AT45DB642D(tmp_path)
    write_buffer(chip, 1, b"ride 42")
    chip.transaction(b"\x86" + addr(8191), 0.0)
    chip.flush()
    del chip
    again = AT45DB642D(tmp_path)
    assert read_page(again, 8191, 7) == b"ride 42"
    assert again.erase_counts[8191] == 1
    assert (tmp_path / "dataflash.bin").stat().st_size == 8192 * 1056


def test_sibling_rewrite_rule_is_reported(chip):
    write_buffer(chip, 0, b"log")
    for k in range(df.SIBLING_LIMIT + 1):                 # one page of sector 1 (256-511)
        chip.transaction(b"\x83" + addr(300), 10.0 * k)
    due = chip.rewrite_due()
    assert 300 not in due and 256 in due and 511 in due and 512 not in due
    chip.transaction(b"\x58" + addr(256), 1e6)            # auto page rewrite of one sibling
    assert 256 not in chip.rewrite_due()


def test_power_of_two_configuration(tmp_path):
    chip = AT45DB642D(tmp_path)
    chip.transaction(b"\x3d\x2a\x80\xa6", 0.0)
    assert chip.transaction(b"\xd7\x00", 0.0)[1] & 1 and chip.page_size == 1024
    assert AT45DB642D(tmp_path).page_size == 1024        # one-time, persistent


@pytest.fixture(scope="module")
def shared_chip(tmp_path_factory):
    return AT45DB642D(tmp_path_factory.mktemp("fuzz"))


@given(st.binary(max_size=40))
def test_any_command_never_raises(shared_chip, tx):
    rx = shared_chip.transaction(tx, 1e9)
    assert len(rx) == len(tx)


def test_unknown_and_truncated_commands_are_ignored(chip):
    assert chip.transaction(b"\x42\x00\x00", 0.0) == b"\xff\xff\xff"
    chip.transaction(b"\x83\x00", 0.0)                     # address cut short
    assert chip.ignored == 2 and not chip.busy(0.0)
    assert np.all(chip.erase_counts == 0)


@settings(max_examples=30, deadline=None)
@given(data=st.binary(min_size=1056, max_size=1056), eighth=st.integers(0, 7))
def test_a_power_cut_inside_a_program_leaves_the_page_torn(tmp_path_factory, data, eighth):
    """Built-in erase clears the page at once, then the buffer lands in address order,
    an eighth at a time with the time passed; a chip dropped (power lost) keeps the page as the last clock
    left it, and a new chip on the same files reads that torn page."""
    folder = tmp_path_factory.mktemp("df")
    chip = AT45DB642D(folder)
    write_buffer(chip, 0, b"\x00" * 1056)
    chip.transaction(b"\x83" + addr(5), 0.0)
    chip.flush()                                        # page 5 all zeros, landed
    write_buffer(chip, 0, data, now=1.0)
    chip.transaction(b"\x83" + addr(5), 1.0)
    t = 1.0 + (eighth + 0.5) / 8 * df.T_PROGRAM_ERASE    # inside the program's eighth-th eighth
    chip.transaction(b"\xd7\x00", t)                    # the firmware polls the ready bit
    del chip                                            # power lost: no flush, no close
    torn = AT45DB642D(folder).page(5)
    due = eighth * 132                                  # it lands in eighths of the page
    assert torn[:due] == data[:due] and torn[due:] == b"\xff" * (1056 - due)


def test_a_program_lands_whole_by_its_end_and_on_flush(tmp_path):
    chip = AT45DB642D(tmp_path)
    write_buffer(chip, 1, b"page" * 264)
    chip.transaction(b"\x86" + addr(9), 0.0)
    assert chip.transaction(b"\xd7\x00", df.T_PROGRAM_ERASE)[1] & 0x80
    assert chip.page(9) == b"page" * 264
    write_buffer(chip, 1, b"next" * 264, now=1.0)
    chip.transaction(b"\x86" + addr(10), 1.0)
    chip.flush()                                        # a clean power-off waits for ready
    assert AT45DB642D(tmp_path).page(10) == b"next" * 264
