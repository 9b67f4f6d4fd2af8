"""Shared fixtures of the tools' tests: the in-process ``mrs`` (a command line run through
``tools.cli.main`` with its output captured), and two rides with setups that differ."""
import pytest

from tools import cli


@pytest.fixture
def mrs_here(capsys):
    """``mrs_here(*args)`` → (exit code, stdout, stderr)."""
    def run(*args):
        code = cli.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err
    return run


@pytest.fixture(scope="session")
def two_rides(tmp_path_factory):
    """Two rides of a rev-2 board on root-garden (it bottoms out), downloaded off its chip
    dump into files: ride 1 (10 s) on skyhook-cont at sky_gain 500; ride 2 (10 s) started
    at sky_gain 900, raised to 1200 at 5 s while recording, its saddle sensor disconnected
    from 7 s to 7.5 s (the coil to fail-safe). Returns (folder, [ride files], the tick of
    ride 2's change since its start)."""
    import hal
    from firmware.app import main as firmware
    from tools.bench import recording, scenarios
    from tools.logs import rides

    folder = tmp_path_factory.mktemp("two-rides")
    block = recording.user_block(1, "skyhook-cont", revision=2, sky_gain=500)
    (folder / "board").mkdir()
    board = recording.board_for(folder / "board", scenarios.SCENARIOS["root-garden"], 1, block, revision=2)
    board.boot(firmware)
    app = board.main_loop.__self__
    board.run(10.0)
    app.logger.stop()
    board.run(0.1)
    app.params.set("sky_gain", 900)
    started = app.logger.start(app.ticks).start_tick
    board.run(5.0)
    app.params.set("sky_gain", 1200)
    changed = app.ticks - started
    board.run(2.0)
    board.inject_fault(hal.CH_SADDLE_Z, "disconnected")
    board.run(0.5)
    board.inject_fault(hal.CH_SADDLE_Z, None)
    board.run(2.5)
    app.logger.stop()
    board.run(0.1)
    board.close()
    dump = rides.DumpRides(folder / "board")
    files = []
    for n in (1, 2):
        path = folder / f"ride-{n:04d}.bin"
        path.write_bytes(dump.data(n))
        files.append(path)
    return folder, files, changed
