"""The environment around the readers: concurrent runs, full disks, outputs
that would overwrite inputs, odd names, hostile sizes and values.

Each case runs `dsag` as a user types it (a subprocess) and checks the exit
code, the message and the bytes of every output before and after.

    /usr/bin/python3 robustness_test.py BIN_DIR [unittest args]

Needs Debian's python3-numpy, -h5py and -joblib. The full-disk cases mount a
small tmpfs and run only as root (skipped with a message otherwise).
"""
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import h5py
import joblib
import numpy as np

BIN = None  # Folder holding dsag (argv[1]).


def dsag(*args, cwd=None, env=None):
    """Runs dsag; returns (rc, stdout, stderr)."""
    p = subprocess.run([os.path.join(BIN, "dsag"), *args], cwd=cwd, env=env,
                       capture_output=True, text=True, errors="replace", timeout=600)
    return p.returncode, p.stdout, p.stderr


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def tree_digest(root):
    """Names and bytes of every file under root."""
    out = {}
    for folder, _, files in os.walk(root):
        for name in files:
            p = os.path.join(folder, name)
            out[os.path.relpath(p, root)] = digest(p)
    return out


class Workspace(unittest.TestCase):
    """A fresh folder per test, with small synthetic corpora made on demand."""

    corpora = {}
    shared = None

    @classmethod
    def setUpClass(cls):
        if Workspace.shared is None:
            Workspace.shared = tempfile.mkdtemp(prefix="dsag-robustness-")

    def setUp(self):
        self.dir = tempfile.mkdtemp(dir=Workspace.shared)

    def corpus(self, fmt="expose", classes=2, per_class=3):
        key = (fmt, classes, per_class)
        if key not in Workspace.corpora:
            path = os.path.join(Workspace.shared, "corpus-%s-%d-%d" % key)
            rc, _, err = dsag("synth", "--out", path, "--format", fmt, "--classes", str(classes),
                              "--per-class", str(per_class), "-q")
            self.assertEqual(rc, 0, err)
            Workspace.corpora[key] = path
        copy = os.path.join(self.dir, "corpus")
        shutil.copytree(Workspace.corpora[key], copy, symlinks=True)
        return copy

    def path(self, *parts):
        return os.path.join(self.dir, *parts)

    def assertNoStrays(self, folder):
        names = os.listdir(folder)
        self.assertFalse([n for n in names if ".tmp-" in n or n.endswith(".lock")], names)


class TwoRunsOneOutput(Workspace):
    def test_a_second_writer_is_refused_naming_the_holder(self):
        corpus = self.corpus(per_class=30)
        out = self.path("X.h5")
        first = subprocess.Popen([os.path.join(BIN, "dsag"), "prep", "--in", corpus, "--out", out,
                                  "-q", "--threads", "1"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 60
        while not os.path.exists(out + ".lock") and time.time() < deadline:
            time.sleep(0.01)
        self.assertTrue(os.path.exists(out + ".lock"), "the first run never took its lock")
        rc, _, err = dsag("prep", "--in", corpus, "--source", "expose", "--out", out, "-q")
        first_err = first.communicate()[1]
        self.assertEqual(first.returncode, 0, first_err)
        self.assertEqual(rc, 1, err)
        self.assertIn("is being written by another dsag run (pid %d" % first.pid, err)
        self.assertNotIn("unable to create file", err)
        # The first run's output is whole and the lock is gone.
        rc, out_text, err = dsag("validate", out)
        self.assertEqual(rc, 0, out_text + err)
        self.assertNoStrays(self.dir)

    def test_a_stale_lock_of_a_dead_process_is_taken_over(self):
        corpus = self.corpus()
        out = self.path("X.h5")
        dead = subprocess.Popen(["true"])
        dead.wait()
        with open(out + ".lock", "w") as f:
            f.write("%d\n" % dead.pid)
        rc, _, err = dsag("prep", "--in", corpus, "--out", out, "-q")
        self.assertEqual(rc, 0, err)
        self.assertFalse(os.path.exists(out + ".lock"))

    def test_two_renders_of_one_picture(self):
        corpus = self.corpus()
        data = self.path("d.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", data, "-q")[0], 0)
        lock = self.path("s.png.lock")
        # A live holder (this process keeps the flock) makes render refuse.
        import fcntl
        with open(lock, "w") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            f.write("%d\n" % os.getpid())
            f.flush()
            rc, _, err = dsag("render", "--in", data, "--out", self.path("s.png"))
            self.assertEqual(rc, 1, err)
            self.assertIn("pid %d" % os.getpid(), err)
        os.unlink(lock)
        self.assertFalse(os.path.exists(self.path("s.png")))


class InputsAreNeverOverwritten(Workspace):
    def refused(self, args, inputs):
        before = {p: (tree_digest(p) if os.path.isdir(p) else digest(p)) for p in inputs}
        rc, out, err = dsag(*args)
        self.assertEqual(rc, 1, out + err)
        after = {p: (tree_digest(p) if os.path.isdir(p) else digest(p)) for p in inputs}
        self.assertEqual(before, after)
        return err

    def test_prep_out_inside_the_input_tree(self):
        corpus = self.corpus()
        err = self.refused(["prep", "--in", corpus, "--out", os.path.join(corpus, "x.h5")], [corpus])
        self.assertIn("inside the input folder --in", err)
        self.assertFalse(os.path.exists(os.path.join(corpus, "x.h5.journal")))

    def test_prep_out_equal_to_an_input_file_or_the_manifest(self):
        corpus = self.corpus()
        manifest = self.path("m.csv")
        shutil.copy(os.path.join(corpus, "manifest.csv"), manifest)
        err = self.refused(["prep", "--in", corpus, "--manifest", manifest, "--out", manifest],
                           [corpus, manifest])
        self.assertIn("is the input --manifest", err)
        npz = next(os.path.join(d, f) for d, _, fs in os.walk(corpus) for f in fs if f.endswith(".npz"))
        self.refused(["prep", "--in", corpus, "--out", npz], [corpus])

    def test_links_are_resolved(self):
        corpus = self.corpus()
        os.symlink(corpus, self.path("link"))
        err = self.refused(["prep", "--in", self.path("link"), "--out", os.path.join(corpus, "y.h5")],
                           [corpus])
        self.assertIn("inside the input folder", err)

    def test_render_onto_its_input_and_refine_in_place(self):
        corpus = self.corpus()
        data = self.path("d.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", data, "-q")[0], 0)
        self.refused(["render", "--in", data, "--out", data], [data])
        # refine --in X --out X is an atomic in-place rewrite.
        rc, _, err = dsag("refine", "--in", data, "--out", data, "--method", "savgol", "-q")
        self.assertEqual(rc, 0, err)
        self.assertEqual(dsag("validate", data)[0], 0)
        self.assertNoStrays(self.dir)

    def test_empty_out_writes_nothing(self):
        corpus = self.corpus()
        rc, _, err = dsag("prep", "--in", corpus, "--out", "", cwd=self.dir)
        self.assertEqual(rc, 1, err)
        self.assertIn("--out is empty", err)
        self.assertEqual(os.listdir(self.dir), ["corpus"])

    def test_missing_output_folder_is_named_before_any_work(self):
        corpus = self.corpus()
        rc, _, err = dsag("prep", "--in", corpus, "--out", self.path("nowhere", "x.h5"))
        self.assertEqual(rc, 1, err)
        self.assertIn("does not exist", err)


@unittest.skipUnless(os.geteuid() == 0 and shutil.which("mount"), "needs root to mount a tmpfs")
class FullDisk(Workspace):
    def setUp(self):
        super().setUp()
        self.mount = self.path("small")
        os.mkdir(self.mount)
        p = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", self.mount],
                           capture_output=True, text=True)
        if p.returncode != 0:
            self.skipTest("cannot mount a tmpfs here: " + p.stderr.strip())

    def tearDown(self):
        subprocess.run(["umount", "-l", self.mount])

    def test_prep_keeps_the_old_output_and_resume_redoes_what_was_not_written(self):
        small = self.corpus(per_class=3)
        big = os.path.join(Workspace.shared, "big-" + os.path.basename(self.dir))
        rc, _, err = dsag("synth", "--out", big, "--format", "expose", "--classes", "4",
                          "--per-class", "30", "-q")
        self.assertEqual(rc, 0, err)
        out = os.path.join(self.mount, "X.h5")
        self.assertEqual(dsag("prep", "--in", small, "--out", out, "-q")[0], 0)
        before = digest(out)
        rc, _, err = dsag("prep", "--in", big, "--out", out, "-q")
        self.assertEqual(rc, 2, err)
        self.assertIn("no space left on device", err)
        self.assertNotIn("HDF5-DIAG", err)
        self.assertEqual(digest(out), before, "the previous complete output changed")
        names = os.listdir(self.mount)
        self.assertFalse([n for n in names if ".tmp-" in n or n.endswith(".lock")], names)
        journal = os.listdir(out + ".journal")
        self.assertFalse([n for n in journal if ".tmp-" in n], journal)
        # Space freed: --resume ends with every video, none as an internal error.
        subprocess.run(["mount", "-o", "remount,size=128m", self.mount], check=True)
        rc, text, err = dsag("prep", "--in", big, "--out", out, "--resume", "-q", "--json")
        self.assertEqual(rc, 0, err)
        resumed = json.loads(text)
        self.assertGreater(resumed["resumed"], 0)
        self.assertEqual(resumed["internal_errors"], 0)
        rc, text, err = dsag("prep", "--in", big, "--out", self.path("whole.h5"), "-q", "--json")
        whole = json.loads(text)
        for key in ("videos", "sequences", "frames", "rejects", "rejects_by_reason"):
            self.assertEqual(resumed[key], whole[key], key)
        shutil.rmtree(big)

    def test_a_picture_on_a_full_disk(self):
        corpus = self.corpus()
        data = self.path("d.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", data, "-q")[0], 0)
        with open(os.path.join(self.mount, "filler"), "wb") as f:
            try:
                f.write(b"\0" * (9 << 20))
            except OSError:
                pass
        rc, _, err = dsag("render", "--in", data, "--out", os.path.join(self.mount, "s.png"))
        self.assertEqual(rc, 2, err)
        self.assertIn("no space left on device", err)
        self.assertEqual(sorted(os.listdir(self.mount)), ["filler"])


class OddNames(Workspace):
    def test_a_folder_name_that_is_not_utf8(self):
        corpus = self.corpus()
        first = sorted(os.listdir(corpus))[0]
        os.rename(os.path.join(corpus, first).encode(),
                  os.path.join(corpus, "x").encode() + b"\xff" + first.encode())
        out = self.path("X.h5")
        rc, text, err = dsag("prep", "--in", corpus, "--out", out, "-q")
        self.assertIn(rc, (0, 1), err)
        self.assertEqual(dsag("validate", out)[0], 0)
        with h5py.File(out, "r") as f:
            rejects = list(f["rejects/name"].asstr()[()])
            for column in ("sequences/name", "classes/names"):
                list(f[column].asstr()[()])  # Valid UTF-8 everywhere.
            f.attrs["command_line"]
        self.assertIn("x\\xFF" + first, rejects)

    def test_validate_names_a_name_that_is_not_utf8(self):
        corpus = self.corpus()
        out = self.path("X.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", out, "-q")[0], 0)
        with h5py.File(out, "r+") as f:
            names = f["sequences/name"]
            raw = [bytes(n) for n in names[()]]
            raw[0] = raw[0] + b"\xff"
            dtype = h5py.string_dtype("utf-8")
            del f["sequences/name"]
            f.create_dataset("sequences/name", data=np.array(raw, dtype=object), dtype=dtype)
        rc, text, err = dsag("validate", out)
        self.assertEqual(rc, 1, text + err)
        self.assertIn("not valid UTF-8", text + err)

    def test_a_symlink_loop_in_the_input_is_one_reject(self):
        corpus = self.corpus()
        os.symlink("loop", os.path.join(corpus, "loop"))
        os.symlink("nothing-there", os.path.join(corpus, "dangling"))
        out = self.path("X.h5")
        rc, text, err = dsag("prep", "--in", corpus, "--out", out, "-q")
        self.assertEqual(rc, 0, err)
        with h5py.File(out, "r") as f:
            names = list(f["rejects/name"].asstr()[()])
            details = list(f["rejects/detail"].asstr()[()])
        self.assertIn("loop", names)
        self.assertIn("dangling", names)
        self.assertTrue(any("cannot be followed" in d for d in details), details)


class WrongNumbers(Workspace):
    def test_fid_refuses_a_covariance_that_is_not_semidefinite(self):
        d = 8
        np.savez(self.path("real.npz"), mu=np.zeros(d), sigma=np.eye(d))
        np.savez(self.path("bad.npz"), mu=np.ones(d), sigma=-5 * np.eye(d))
        rc, out, err = dsag("metrics", "fid", "--real", self.path("real.npz"), "--generated",
                            self.path("bad.npz"))
        self.assertEqual(rc, 1, out + err)
        self.assertIn("positive semi-definite", err)
        self.assertIn("bad.npz", err)

    def test_fid_accepts_float32_statistics(self):
        rng = np.random.default_rng(0)
        x = rng.normal(size=(200, 16)).astype(np.float32)
        y = rng.normal(size=(200, 16)).astype(np.float32) + 0.5
        for name, v in (("a", x), ("b", y)):
            np.savez(self.path(name + ".npz"), mu=v.mean(0), sigma=np.cov(v, rowvar=False).astype(np.float32))
        rc, out, err = dsag("metrics", "fid", "--real", self.path("a.npz"), "--generated",
                            self.path("b.npz"), "--json")
        self.assertEqual(rc, 0, err)
        self.assertGreater(json.loads(out)["fid"], 0)

    def test_mmd_refuses_values_that_overflow(self):
        rng = np.random.default_rng(0)
        np.save(self.path("r.npy"), rng.normal(size=(10, 4, 6)) * 1e160)
        np.save(self.path("g.npy"), rng.normal(size=(10, 4, 6)) * 1e160)
        rc, out, err = dsag("metrics", "mmd", "--real", self.path("r.npy"), "--generated",
                            self.path("g.npy"))
        self.assertEqual(rc, 1, out + err)
        self.assertIn("overflow", err)
        self.assertIn("e+160", err)

    def test_diversity_of_huge_but_finite_features(self):
        rng = np.random.default_rng(0)
        np.save(self.path("f.npy"), rng.normal(size=(40, 8)) * 1e200)
        np.save(self.path("l.npy"), np.arange(40) % 2)
        rc, out, err = dsag("metrics", "diversity", "--features", self.path("f.npy"), "--labels",
                            self.path("l.npy"), "--json")
        self.assertEqual(rc, 0, err)
        self.assertGreater(json.loads(out)["diversity"], 1e199)

    def test_label_errors_name_the_labels_file(self):
        rng = np.random.default_rng(0)
        np.save(self.path("f.npy"), rng.normal(size=(6, 3)))
        np.save(self.path("labels.npy"), np.array([0, 0, 2, 2, 0, 2]))  # Class 1 empty.
        rc, out, err = dsag("metrics", "diversity", "--features", self.path("f.npy"), "--labels",
                            self.path("labels.npy"), "--json")
        self.assertEqual(rc, 0, err)  # Scored over the classes present.
        self.assertEqual(json.loads(out)["absent_classes"], [1])
        rc, _, err = dsag("metrics", "diversity", "--features", self.path("f.npy"), "--labels",
                          self.path("labels.npy"), "--num-classes", "2")
        self.assertEqual(rc, 1, err)
        self.assertIn("labels.npy", err)
        np.save(self.path("r.npy"), rng.normal(size=(6, 2, 3)))
        np.save(self.path("g.npy"), rng.normal(size=(6, 2, 3)))
        np.save(self.path("lr.npy"), np.array([0, 0, 0, 1, 1, 1]))
        np.save(self.path("lg.npy"), np.array([0, 0, 0, 0, 0, 0]))
        rc, _, err = dsag("metrics", "mmd", "--real", self.path("r.npy"), "--generated",
                          self.path("g.npy"), "--labels-real", self.path("lr.npy"),
                          "--labels-generated", self.path("lg.npy"))
        self.assertEqual(rc, 1, err)
        self.assertIn("lg.npy", err)


class HostileSizes(Workspace):
    def max_rss_mb_of(self, args):
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        rc, out, err = dsag(*args)
        after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        return rc, out, err, max(before, after) / 1024.0

    def test_a_pickle_bomb_is_one_reject(self):
        corpus = self.corpus(fmt="vibe")
        victim = sorted(d for d in os.listdir(corpus) if os.path.isdir(os.path.join(corpus, d)))[0]
        # 200 MB of zeros in a joblib file of about 200 KB.
        joblib.dump({1: {"pose": np.zeros((200 << 20) // 8)}},
                    os.path.join(corpus, victim, "vibe_output.pkl"), compress=3)
        self.assertLess(os.path.getsize(os.path.join(corpus, victim, "vibe_output.pkl")), 1 << 20)
        out = self.path("X.h5")
        rc, text, err, rss = self.max_rss_mb_of(["prep", "--in", corpus, "--source", "vibe",
                                                 "--out", out, "-q"])
        self.assertIn(rc, (0, 1), err)  # 1: no sequence of this tiny corpus survived.
        self.assertLess(rss, 400)
        with h5py.File(out, "r") as f:
            names = list(f["rejects/name"].asstr()[()])
            details = list(f["rejects/detail"].asstr()[()])
        detail = details[names.index(victim)]
        self.assertIn("decompression bomb", detail)
        self.assertIn("vibe_output.pkl", detail)

    def test_an_npz_bomb_is_one_reject(self):
        corpus = self.corpus(fmt="expose")
        victim = sorted(d for d in os.listdir(corpus) if os.path.isdir(os.path.join(corpus, d)))[0]
        frames = sorted(os.listdir(os.path.join(corpus, victim)))
        npz = [os.path.join(corpus, victim, frames[0], f)
               for f in os.listdir(os.path.join(corpus, victim, frames[0])) if f.endswith(".npz")][0]
        with np.load(npz, allow_pickle=True) as z:
            members = {k: z[k] for k in z.files}
        members["joints"] = np.zeros((10_000_000, 3), np.float32)  # 120 MB, about 120 KB zipped.
        np.savez_compressed(npz, **members)
        self.assertLess(os.path.getsize(npz), 1 << 20)
        out = self.path("X.h5")
        rc, text, err, rss = self.max_rss_mb_of(["prep", "--in", corpus, "--out", out, "-q"])
        self.assertIn(rc, (0, 1), err)
        self.assertLess(rss, 400)
        with h5py.File(out, "r") as f:
            names = list(f["rejects/name"].asstr()[()])
            details = list(f["rejects/detail"].asstr()[()])
        # The frame is one reject row of the video ("<video>/<frame>").
        frame_rows = [d for n, d in zip(names, details) if n.startswith(victim + "/")]
        self.assertTrue(any("decompression bomb" in d and "joints.npy" in d for d in frame_rows),
                        frame_rows)

    def test_threads_are_capped(self):
        corpus = self.corpus()
        start = time.time()
        rc, _, err = dsag("prep", "--in", corpus, "--out", self.path("X.h5"), "--threads", "100000")
        self.assertEqual(rc, 0, err)
        self.assertIn("capped at", err)
        self.assertLess(time.time() - start, 120)

    def test_negative_threads_message(self):
        rc, _, err = dsag("prep", "--in", ".", "--out", self.path("X.h5"), "--threads", "-1")
        self.assertEqual(rc, 1, err)
        self.assertIn("expected a whole number >= 0, found '-1'", err)
        self.assertLess(len(err), 400)


class Messages(Workspace):
    def test_a_flipped_header_byte_is_named_a_checksum_failure(self):
        corpus = self.corpus()
        out = self.path("X.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", out, "-q")[0], 0)
        data = bytearray(open(out, "rb").read())
        seen = 0
        for offset in range(48, 2000, 97):
            flipped = bytearray(data)
            flipped[offset] ^= 0xFF
            with open(self.path("flip.h5"), "wb") as f:
                f.write(flipped)
            rc, text, err = dsag("validate", self.path("flip.h5"))
            if rc == 0:
                continue  # A byte HDF5 never reads.
            self.assertEqual(rc, 1, text + err)
            self.assertNotIn("is missing", text + err)
            self.assertNotIn("is not a dataset", text + err)
            seen += "checksum" in text + err
        self.assertGreater(seen, 5)

    def test_render_fps_must_be_a_rate(self):
        corpus = self.corpus()
        data = self.path("d.h5")
        self.assertEqual(dsag("prep", "--in", corpus, "--out", data, "-q")[0], 0)
        for bad in ("-1", "nan", "0", "inf"):
            rc, _, err = dsag("render", "--in", data, "--out", self.path("v.mp4"), "--fps", bad)
            self.assertEqual(rc, 1, bad + ": " + err)
            self.assertIn("--fps", err)
        self.assertFalse(os.path.exists(self.path("v.mp4")))


if __name__ == "__main__":
    BIN = sys.argv.pop(1)
    try:
        unittest.main(verbosity=2)
    finally:
        if Workspace.shared:
            shutil.rmtree(Workspace.shared, ignore_errors=True)
