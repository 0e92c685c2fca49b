"""``python -m service.devtools.base_image Dockerfile``: pin ``FROM`` to the current digest.

Asks Docker Hub's registry (anonymous pull token, then ``HEAD`` of the tag's manifest with
the index media types) for the digest of the multi-platform index of the Dockerfile's base
tag, and rewrites ``FROM repo:tag@sha256:<old>`` with it (``make base-image``).
"""

from __future__ import annotations

import json
import pathlib
import re
import sys
import urllib.request

__all__ = ["FROM_PIN", "current_digest", "main", "repin"]

#: ``FROM name:tag@sha256:<64 hex>`` (the official images are ``library/<name>``).
FROM_PIN = re.compile(
    r"^FROM (?P<name>[a-z0-9._/-]+):(?P<tag>[\w.-]+)@(?P<digest>sha256:[0-9a-f]{64})", re.M
)

_INDEX_TYPES = ", ".join(
    (
        "application/vnd.oci.image.index.v1+json",
        "application/vnd.docker.distribution.manifest.list.v2+json",
    )
)


def current_digest(name: str, tag: str, *, timeout_s: float = 20.0) -> str:
    """``sha256:...`` of ``name:tag``'s index on Docker Hub now (network; raises ``OSError``)."""
    repo = name if "/" in name else f"library/{name}"
    token_url = (
        f"https://auth.docker.io/token?service=registry.docker.io&scope=repository:{repo}:pull"
    )
    with urllib.request.urlopen(token_url, timeout=timeout_s) as answer:
        token = json.load(answer)["token"]
    request = urllib.request.Request(
        f"https://registry-1.docker.io/v2/{repo}/manifests/{tag}",
        method="HEAD",
        headers={"Authorization": f"Bearer {token}", "Accept": _INDEX_TYPES},
    )
    with urllib.request.urlopen(request, timeout=timeout_s) as answer:
        digest = str(answer.headers["Docker-Content-Digest"])
    if not re.fullmatch(r"sha256:[0-9a-f]{64}", digest):
        raise OSError(f"the registry answered no digest for {name}:{tag}: {digest!r}")
    return digest


def repin(text: str, digest: str) -> str:
    """``text`` with the digest of every pinned ``FROM`` replaced by ``digest``."""
    if not FROM_PIN.search(text):
        raise ValueError("no `FROM name:tag@sha256:<digest>` line to re-pin")
    return FROM_PIN.sub(lambda m: f"FROM {m['name']}:{m['tag']}@{digest}", text)


def main(argv: list[str] | None = None) -> int:
    """Re-pin the Dockerfile given as the only argument; 1 when the registry is unreachable."""
    (path,) = sys.argv[1:] if argv is None else argv
    dockerfile = pathlib.Path(path)
    text = dockerfile.read_text()
    pin = FROM_PIN.search(text)
    if pin is None:
        print(f"{path}: no `FROM name:tag@sha256:<digest>` line", file=sys.stderr)
        return 1
    try:
        digest = current_digest(pin["name"], pin["tag"])
    except OSError as exc:
        print(f"cannot ask the registry for {pin['name']}:{pin['tag']}: {exc}", file=sys.stderr)
        return 1
    dockerfile.write_text(repin(text, digest))
    print(f"{pin['name']}:{pin['tag']}: {pin['digest']} -> {digest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
