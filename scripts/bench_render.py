"""Frames per second of episode videos (render + overlay + encode) and memory over a long one.

    python scripts/bench_render.py [--frames 300] [--long-frames 1500] [--size 320x240]

1. Speed: one episode rendered at every control step (--every 1), timed over the frame loop
   only (stepping, rendering, trail, overlay, H.264 encoding; not the one-off set-up), for
   the top camera alone and for the default top + follow side by side.
2. Memory: resident memory of this process and of the ffmpeg encoder, sampled every 0.2 s
   during a --long-frames video. Frames are streamed to ffmpeg, so both stay flat; holding
   them would cost width x height x 3 bytes each (1500 top+follow frames at 320x240: 690 MB).

The robot follows a fixed scripted command (a wide curve), so the numbers do not depend on
a learner; the path is long enough to exercise the trail.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from chaos_mj.viz import video as render

SPEED_TARGET_FPS = 15.0


class CurvingPolicy:
    """Full speed on the left wheel, a bit less on the right: a wide circle."""

    action = np.array([0.5, 0.42])
    last_td = last_output_change = 0.0  # the Learner protocol's read-outs

    def begin_episode(self, obs):
        return self.action

    def observe(self, reward, obs, discount, last, learn=False):
        return None if last else self.action


def _video(directory: Path, name: str, steps: int, cameras, width: int, height: int):
    options = render.VideoOptions(width=width, height=height, cameras=tuple(cameras), every=1,
                                  max_steps=steps, hold_seconds=0.0)
    subject = render.Subject("bench", CurvingPolicy(), "reach_avoid",
                             {"time_limit_steps": steps + 10})
    # Far from the goal and the obstacle so the episode runs its full length.
    layout = render.chosen_layout("reach_avoid", {}, [-6.0, -6.0, 0.0, 6.0, 6.0])
    return render.render_episodes([subject], [layout], directory / f"{name}.mp4", options)


def _memory_mb(pid: int | str, field: str) -> float:
    """VmRSS (now) or VmHWM (peak) of a process from /proc, in MB; 0 if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def _child_pids() -> list[int]:
    pids = []
    for task in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{task}/children") as f:
                pids += [int(p) for p in f.read().split()]
        except OSError:
            pass
    return pids


class MemorySampler(threading.Thread):
    """Samples this process's and its children's (ffmpeg's) resident memory."""

    def __init__(self, period: float = 0.2):
        super().__init__(daemon=True)
        self.period, self.samples = period, []
        self.encoder_peak = 0.0
        self._halt = threading.Event()

    def run(self):
        while not self._halt.wait(self.period):
            children = _child_pids()
            self.samples.append((_memory_mb("self", "VmRSS"),
                                 sum(_memory_mb(p, "VmRSS") for p in children)))
            for pid in children:
                self.encoder_peak = max(self.encoder_peak, _memory_mb(pid, "VmHWM"))

    def stop(self):
        self._halt.set()
        self.join()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames per speed run")
    parser.add_argument("--long-frames", type=int, default=1500, help="frames of the memory run")
    parser.add_argument("--size", default="320x240", help="panel size WxH (default 320x240)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _video(tmp, "warmup", 20, ["top", "follow"], width, height)  # JIT, GL, ffmpeg start
        load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
        print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}, {os.cpu_count()} CPUs, "
              f"load average {load} (other work slows these numbers down)")
        print(f"render speed at {width}x{height} per panel, every control step, "
              f"{args.frames} frames (render + trail + overlay + encode):")
        speeds = {}
        for cameras in (["top"], ["top", "follow"]):
            report = _video(tmp, "+".join(cameras), args.frames - 1, cameras, width, height)
            fps = report.frames / report.loop_seconds
            speeds["+".join(cameras)] = fps
            print(f"  {'+'.join(cameras):11s} {report.width}x{report.height}: "
                  f"{fps:6.1f} frames/s ({1000 / fps:5.1f} ms a frame)")

        sampler = MemorySampler()
        sampler.start()
        report = _video(tmp, "long", args.long_frames - 1, ["top", "follow"], width, height)
        sampler.stop()
        own = [own for own, _ in sampler.samples]
        encoder = [enc for _, enc in sampler.samples if enc > 0]
        tenth = max(1, len(own) // 10)
        frame_mb = report.width * report.height * 3 / 2**20
        print(f"memory over a {report.frames}-frame {report.width}x{report.height} video "
              f"({report.loop_seconds:.0f} s, {len(own)} samples; holding the frames would "
              f"take {frame_mb * report.frames:.0f} MB):")
        print(f"  this process: RSS {own[0]:.0f} MB at the start, {max(own[:tenth]):.0f} MB "
              f"peak in the first tenth, {max(own):.0f} MB peak overall, {own[-1]:.0f} MB at "
              f"the end (growth after the first tenth {max(own) - max(own[:tenth]):+.1f} MB)")
        if encoder:
            print(f"  ffmpeg encoder: RSS {encoder[0]:.0f} MB at the start, {max(encoder):.0f} "
                  f"MB peak (VmHWM {sampler.encoder_peak:.0f} MB)")

    ok = speeds["top"] >= SPEED_TARGET_FPS
    print(f"target >= {SPEED_TARGET_FPS:g} frames/s for the top view: {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
