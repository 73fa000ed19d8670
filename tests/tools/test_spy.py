"""tools/hdrac spy under Xvfb, inside netns-run, while HDRAC_STATE is published: lcm-spy must find every
hdrac type in the jar (its own "Found N LCM types" line) and show the channel decoded (its row's Type
cell is not empty). The screenshot goes to $HDRAC_TEST_OUT/spy.png. Xvfb, ImageMagick's import and Java
come with scripts/bootstrap.sh: without one the test fails, naming it."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import paths  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17791"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
DISPLAY = f":{60 + PORT % 30}"


def row_ink(shot):
    """Dark pixels in the Channel and Type cells of lcm-spy's first table row (header at y 0-18, first row
    at y 20-38; Channel x 0-160, Type x 165-320)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    img = plt.imread(shot)
    if img.ndim == 3:  # an all-black screen is saved as greyscale
        img = img[..., :3].mean(axis=2)
    row = img[21:37]
    return int((row[:, 5:160] < 0.5).sum()), int((row[:, 168:320] < 0.5).sum())


def main():
    for tool in ("Xvfb", "import", "java"):
        if not shutil.which(tool):
            print(f"FAIL {tool} not found (scripts/bootstrap.sh installs it)")
            return 1
    out = os.environ.get("HDRAC_TEST_OUT") or tempfile.mkdtemp(prefix="hdrac-spy-")
    os.makedirs(out, exist_ok=True)
    with zipfile.ZipFile(paths.types_jar()) as jar:
        n_types = sum(1 for n in jar.namelist() if n.startswith("hdrac/") and n.endswith(".class")
                      and "$" not in n)
    hdrac = paths.import_types()
    import lcm
    lc = lcm.LCM(URL)

    xvfb = subprocess.Popen(["Xvfb", DISPLAY, "-screen", "0", "1024x700x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    spy = None
    spy_log = os.path.join(out, "spy.out")
    try:
        time.sleep(1.0)
        env = dict(os.environ, DISPLAY=DISPLAY)
        with open(spy_log, "w") as f:
            spy = subprocess.Popen([HDRAC, "spy", f"--lcm-url={URL}"], stdout=f, stderr=subprocess.STDOUT,
                                   env=env)
        msg = hdrac.joint_state_t()
        msg.num_joints = 6
        msg.position = msg.velocity = msg.torque_applied = [0.0] * 6
        running = threading.Event()
        running.set()

        def publish():
            while running.is_set():
                msg.seq += 1
                msg.utime = msg.seq * 10000
                lc.publish(CH.STATE, msg.encode())
                time.sleep(0.01)

        publisher = threading.Thread(target=publish, daemon=True)
        publisher.start()
        # Java starts slowly on a busy machine: look at the screen and the output every 2 s until the row
        # shows and lcm-spy has said how many types it found (or 120 s).
        shot = os.path.join(out, "spy.png")
        deadline = time.monotonic() + 120
        ink = (0, 0)
        try:
            while time.monotonic() < deadline and spy.poll() is None:
                time.sleep(2.0)
                subprocess.run(["import", "-display", DISPLAY, "-window", "root", shot], check=True, timeout=30)
                ink = row_ink(shot)
                with open(spy_log) as f:
                    said = "LCM types" in f.read()
                if min(ink) >= 20 and said:
                    break
        finally:
            running.clear()
            publisher.join(5)
        if spy.poll() is not None:
            print(f"FAIL: lcm-spy exited with {spy.returncode}; see {spy_log}")
            return 1
    finally:
        if spy is not None and spy.poll() is None:
            spy.send_signal(signal.SIGTERM)
            spy.wait(10)
        xvfb.terminate()
        xvfb.wait(10)

    with open(spy_log) as f:
        text = f.read()
    found = f"Found {n_types} LCM types"
    if found not in text:
        lines = [line for line in text.splitlines() if line.startswith("Found")]
        print(f"FAIL: expected {found!r} in lcm-spy's output, got {lines}")
        return 1

    print(f"{found}; first row ink: channel {ink[0]} px, type {ink[1]} px; screenshot {shot}")
    if min(ink) < 20:
        print("FAIL: the HDRAC_STATE row or its type is missing from lcm-spy's table")
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
