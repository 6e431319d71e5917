"""Ctrl-C during a long run or sweep: SIGINT to a Python process running
one makes it raise KeyboardInterrupt and exit within a second or two (the
run loop looks at the cancel flag every 4096 steps; the waiting thread at
Python's signals every 50 ms)."""

import signal
import subprocess
import sys
import time

import pytest

from conftest import GRAPHS

SCRIPTS = {
    # 60 s of voice is minutes of computing: only an interrupt ends it soon.
    "run": f"g = phonate.Graph.load({str(GRAPHS / 'two_mass_a.ron')!r}); print('started', flush=True); g.run(duration_s=60.0)",
    "sweep": f"print('started', flush=True); phonate.sweep({str(GRAPHS / 'two_mass_a.ron')!r}, grid={{'glottis.tension_q': [1.0, 1.1, 1.2, 1.3]}}, jobs=2, duration_s=60.0)",
}


@pytest.mark.parametrize("what", sorted(SCRIPTS))
def test_sigint_raises_keyboard_interrupt_within_two_seconds(what):
    code = "import phonate\n" + SCRIPTS[what]
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)  # well into the run
    assert p.poll() is None, "the run ended by itself"
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError("no exit 10 s after SIGINT")
    elapsed = time.monotonic() - sent
    # The bound of the issue ("within a second"), with a second of slack for a loaded machine.
    assert elapsed < 2.0, f"exited {elapsed:.2f} s after SIGINT"
    assert "KeyboardInterrupt" in err, err
