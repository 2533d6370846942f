"""The lazily imported modules' stand-in: the module at its first use, and the module itself wherever it goes."""

import pickle
import subprocess
import sys

import cloudpickle

from railvib import lazy


def test_the_stand_in_imports_its_module_at_first_use_only():
    """A stand-in made for a module nothing has imported leaves it unimported until an attribute is asked for; then it
    answers as the module (the same objects), and its attributes are its own from then on."""
    script = ("import sys\nfrom railvib.lazy import Lazy\nm = Lazy('colorsys')\nprint('colorsys' in sys.modules)\n"
              "f = m.rgb_to_hsv\nprint('colorsys' in sys.modules, f is sys.modules['colorsys'].rgb_to_hsv, 'rgb_to_hsv' in vars(m))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.split() == ["False", "True", "True", "True"], (done.stdout, done.stderr)


def test_the_stand_in_pickles_as_its_module():
    """Pickled (a sweep's worker, a function sent by value to Dask), the stand-in comes back as the real module, so a
    function that uses it runs in another process."""
    import xarray

    assert pickle.loads(pickle.dumps(lazy.xr)) is xarray

    xr = lazy.xr  # the stand-in itself in the function's closure

    def dataset():
        return xr.Dataset({"a": ("x", [1.0, 2.0])})

    code = "import pickle, sys; f = pickle.loads(sys.stdin.buffer.read()); print(float(f().a.sum()))"
    done = subprocess.run([sys.executable, "-c", code], input=cloudpickle.dumps(dataset), capture_output=True)
    assert done.returncode == 0 and done.stdout.decode().strip() == "3.0", done.stderr.decode()
