"""Cost of publishing a particle cloud: the device-to-host copy, packing into PointCloud2, publish().

    .venv/bin/python bench/bench_publish.py --particles 240000

The host copy is what Simulation.particles_view() does (wp.copy into reused host buffers; on a
GPU they are pinned). Packing is one numpy structured-array fill and one bytes copy (no per-point
Python). publish() is measured with no subscriber (serialisation and the middleware's write)
under the node's default Fast DDS transport.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "DEFAULT?sockets_size=64MB")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=240_000)
    ap.add_argument("--repeats", type=int, default=30)
    args = ap.parse_args(argv)
    import rclpy
    import warp as wp
    from rclpy.node import Node
    from sensor_msgs.msg import PointCloud2

    from ice_melt_sim.ros.conversions import CloudPacker

    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()  # (errors only, no CUDA notice on a CPU-only machine)
    n = args.particles
    rng = np.random.default_rng(0)
    dev = wp.get_device("cpu")
    x = wp.array(rng.random((n, 3)).astype(np.float32), dtype=wp.vec3, device=dev)
    t = wp.array(rng.random(n).astype(np.float32) + 270, dtype=float, device=dev)
    ph = wp.array(rng.integers(0, 2, n).astype(np.int32), dtype=wp.int32, device=dev)
    bid = wp.array(rng.integers(-1, 5, n).astype(np.int32), dtype=wp.int32, device=dev)
    host = {k: wp.empty_like(a, device="cpu") for k, a in (("position", x), ("temperature_k", t), ("phase", ph),
                                                           ("body_id", bid))}
    src = {"position": x, "temperature_k": t, "phase": ph, "body_id": bid}
    rclpy.init()
    node = Node("bench_publish")
    pub = node.create_publisher(PointCloud2, "bench_particles", 10)
    packer = CloudPacker()
    copy_ms, pack_ms, pub_ms = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for k in host:
            wp.copy(host[k], src[k])
        parts = {k: a.numpy() for k, a in host.items()}
        t1 = time.perf_counter()
        msg = packer.pack(parts, 1.0, "world", include_rigid=True)
        t2 = time.perf_counter()
        pub.publish(msg)
        t3 = time.perf_counter()
        copy_ms.append((t1 - t0) * 1e3)
        pack_ms.append((t2 - t1) * 1e3)
        pub_ms.append((t3 - t2) * 1e3)
    print("| particles | bytes | host copy ms | pack ms | publish ms |")
    print("|---|---|---|---|---|")
    print(f"| {n} | {len(msg.data)} | {statistics.median(copy_ms):.2f} | {statistics.median(pack_ms):.2f} | "
          f"{statistics.median(pub_ms):.2f} |")
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
