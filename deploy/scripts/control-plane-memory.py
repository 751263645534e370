#!/usr/bin/env python3
"""The control plane under hostile local clients (issue 17's reproductions), measured.

Starts `flotilla up` on a one-ticker tree, then against its control socket: one 100 MB request
line, 200 idle connections, 20 `logs -f` followers that never read for 20 s. Prints the
supervisor's resident memory and threads before and after each, and whether `flotilla status`
still answers. Usage: control-plane-memory.py [FLOTILLA_BINARY]
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

FLOTILLA = sys.argv[1] if len(sys.argv) > 1 else "flotilla"
HOST = f"memfig{os.getpid()}"


def proc_status(pid):
    fields = {}
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            key, _, value = line.partition(":")
            fields[key] = value.strip()
    return int(fields["VmRSS"].split()[0]) / 1024, int(fields["Threads"])


def status_answers(env):
    out = subprocess.run([FLOTILLA, "status", "--json", "--host", HOST], env=env,
                         capture_output=True, timeout=30)
    return out.returncode == 0 and b"ticker" in out.stdout


def report(what, pid, env):
    rss, threads = proc_status(pid)
    print(f"{what:<42} rss {rss:7.1f} MB  threads {threads:4d}  status answers: {status_answers(env)}")


def main():
    run_dir = tempfile.mkdtemp(prefix="flotilla-memfig-")
    manifest = os.path.join(run_dir, f"{HOST}.toml")
    with open(manifest, "w") as f:
        f.write(f'host = "{HOST}"\nprefix = "{HOST}"\n[[child]]\nname = "ticker"\nactor = "ticker"\n')
    env = dict(os.environ, FLOTILLA_RUN_DIR=run_dir)
    up = subprocess.Popen([FLOTILLA, "up", manifest], env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sock_path = os.path.join(run_dir, f"{HOST}.sock")
    try:
        deadline = time.time() + 30
        while not (os.path.exists(sock_path) and status_answers(env)):
            if time.time() > deadline:
                sys.exit("flotilla up did not come up")
            time.sleep(0.2)
        report("idle tree", up.pid, env)

        big = socket.socket(socket.AF_UNIX)
        big.connect(sock_path)
        big.settimeout(10)
        sent = 0
        chunk = b"a" * (1 << 20)
        try:
            while sent < 100 << 20:
                big.sendall(chunk)
                sent += len(chunk)
        except OSError:
            pass
        print(f"100 MB line: {sent >> 20} MB accepted before the server closed or stopped reading")
        big.close()
        report("after a 100 MB request line", up.pid, env)

        idle = []
        for _ in range(200):
            s = socket.socket(socket.AF_UNIX)
            try:
                s.connect(sock_path)
                idle.append(s)
            except OSError:
                s.close()
        report(f"{len(idle)} idle connections open", up.pid, env)
        for s in idle:
            s.close()
        time.sleep(6)
        report("idle connections closed (6 s later)", up.pid, env)

        followers = []
        request = (json.dumps({"request": "follow", "actor": "ticker", "lines": 1000}) + "\n").encode()
        for _ in range(20):
            s = socket.socket(socket.AF_UNIX)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            s.connect(sock_path)
            s.sendall(request)
            followers.append(s)
        time.sleep(20)
        report("20 followers that never read, 20 s on", up.pid, env)
        for s in followers:
            s.close()
    finally:
        up.send_signal(signal.SIGTERM)
        try:
            up.wait(timeout=20)
        except subprocess.TimeoutExpired:
            up.kill()
        subprocess.run([FLOTILLA, "down", "--host", HOST], env=env, capture_output=True)
        shutil.rmtree(run_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
