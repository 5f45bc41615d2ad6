"""kept_output: a test class's temp folders are removed when its tests passed and kept when one
failed or its setUpClass failed (run here on small test classes of its own, with a runner of
its own; no DDS). Run: python -m unittest -v tests/python/test_kept_output.py"""
import io
import os
import sys
import unittest
from unittest import mock

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import kept_output  # noqa: E402


def run_class(passes=True, setup_fails=False, per_test=False):
    """Run a fresh KeptOutput class of one test; returns (the folders it made, the runner's result)."""
    made = []

    class Probe(kept_output.KeptOutput, unittest.TestCase):
        @classmethod
        def setUpClass(cls):
            if not per_test:
                made.append(kept_output.scratch_dir(cls, "kept_output_probe_"))
            if setup_fails:
                raise RuntimeError("setUpClass fails")

        def test_one(self):
            if per_test:
                made.append(kept_output.scratch_dir(self, "kept_output_probe_"))
            self.assertTrue(passes)

    suite = unittest.defaultTestLoader.loadTestsFromTestCase(Probe)
    with mock.patch("sys.stderr", io.StringIO()):
        result = unittest.TextTestRunner(stream=io.StringIO(), verbosity=0).run(suite)
    return made, result


class KeptOutputTest(unittest.TestCase):
    def setUp(self):
        os.environ.pop("FORMATION_KEEP_FAULTS", None)

    def test_a_passing_class_leaves_nothing(self):
        for per_test in (False, True):
            made, result = run_class(per_test=per_test)
            self.assertTrue(result.wasSuccessful())
            self.assertEqual(len(made), 1)
            self.assertFalse(os.path.exists(made[0]), f"per_test={per_test}: {made[0]} is left behind")

    def test_a_failing_test_keeps_its_output(self):
        for per_test in (False, True):
            made, result = run_class(passes=False, per_test=per_test)
            self.assertEqual(len(result.failures), 1)
            self.assertTrue(os.path.isdir(made[0]), f"per_test={per_test}: {made[0]} was removed")
            os.rmdir(made[0])

    def test_a_failed_set_up_keeps_its_output(self):
        made, result = run_class(setup_fails=True)
        self.assertEqual(len(result.errors), 1)
        self.assertTrue(os.path.isdir(made[0]))
        os.rmdir(made[0])

    def test_keep_faults_keeps_a_passing_classs_output(self):
        with mock.patch.dict(os.environ, {"FORMATION_KEEP_FAULTS": "1"}):
            made, result = run_class()
        self.assertTrue(result.wasSuccessful())
        self.assertTrue(os.path.isdir(made[0]))
        os.rmdir(made[0])


if __name__ == "__main__":
    unittest.main()
