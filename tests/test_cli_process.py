"""`snowmap` as a whole process freezes the collector's objects; called in a process of
someone else's (main(argv), as these tests do), it leaves the collector alone."""

import gc
import subprocess
import sys

from snowmap.cli import main

SCRIPT = """
import gc, sys
from snowmap.cli import main
sys.argv = ["snowmap", "vehicles"]
main()
print(gc.get_freeze_count())
"""


def test_the_snowmap_process_freezes_its_objects_before_the_exit():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True)
    assert int(out.stdout.split()[-1]) > 10_000  # the imports' objects at least


def test_main_called_with_arguments_leaves_the_collector_alone(capsys):
    before = gc.get_freeze_count()
    assert main(["vehicles"]) == 0
    assert gc.get_freeze_count() == before
