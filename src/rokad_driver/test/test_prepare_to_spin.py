"""A ROKAD process freezes its start-up heap out of the GC and runs a 1 ms GIL interval."""

import subprocess
import sys
import textwrap

CHILD = textwrap.dedent("""
    import gc, sys
    from rokad_driver.threads import prepare_to_spin
    startup = [[i] for i in range(20000)]  # lives for the whole run
    prepare_to_spin()
    tracked = len(gc.get_objects())
    a = []
    a.append(a)  # garbage made while running is still collected
    del a
    print(gc.get_freeze_count(), tracked, gc.collect(), sys.getswitchinterval())
""")


def test_prepare_to_spin_freezes_the_startup_heap_and_shortens_the_switch_interval():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    frozen, tracked, collected, interval = out.stdout.split()
    assert int(frozen) >= 20000 and int(tracked) < 1000
    assert int(collected) >= 1
    assert float(interval) == 0.001
