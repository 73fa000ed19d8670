"""tools/hdrac spy under Xvfb, inside netns-run, while HDRAC_STATE is published: lcm-spy must find every
hdrac type in the jar (its own "Found N LCM types" line) and show the channel decoded (its row's Type
cell is not empty). The screenshot goes to $HDRAC_TEST_OUT/spy.png. Exit 77 (skipped) without Xvfb,
ImageMagick's import or Java."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import paths  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17791"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
DISPLAY = f":{60 + PORT % 30}"


def main():
    for tool in ("Xvfb", "import", "java"):
        if not shutil.which(tool):
            print(f"skipped: {tool} not found")
            return 77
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
        # Java starts slowly on a busy machine: publish until lcm-spy has said what it found, and 3 s more.
        deadline = time.monotonic() + 120
        found_at = None
        while time.monotonic() < deadline and spy.poll() is None:
            msg.seq += 1
            msg.utime = msg.seq * 10000
            lc.publish("HDRAC_STATE", msg.encode())
            time.sleep(0.01)
            if found_at is None and msg.seq % 20 == 0:
                with open(spy_log) as f:
                    if "LCM types" in f.read():
                        found_at = time.monotonic()
            if found_at is not None and time.monotonic() - found_at > 3.0:
                break
        if spy.poll() is not None:
            print(f"FAIL: lcm-spy exited with {spy.returncode}; see {spy_log}")
            return 1
        shot = os.path.join(out, "spy.png")
        subprocess.run(["import", "-display", DISPLAY, "-window", "root", shot], check=True, timeout=30)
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

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    img = plt.imread(shot)[..., :3].mean(axis=2)
    # lcm-spy's table: header row at y 0-18, first channel row at y 20-38; Channel x 0-160, Type x 165-320.
    row = img[21:37]
    channel_ink = int((row[:, 5:160] < 0.5).sum())
    type_ink = int((row[:, 168:320] < 0.5).sum())
    print(f"{found}; first row ink: channel {channel_ink} px, type {type_ink} px; screenshot {shot}")
    if channel_ink < 20 or type_ink < 20:
        print("FAIL: the HDRAC_STATE row or its type is missing from lcm-spy's table")
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
