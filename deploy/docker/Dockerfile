# syntax=docker/dockerfile:1
# The farm's two binaries in one small image: `coordinator` (job queue on SQLite, HTTP API,
# dashboard) and `worker` (simulations). Build from the repository root:
#   docker build -f deploy/docker/Dockerfile -t pulsefarm .
# The same image runs either role; the command picks it (see compose.yaml).

# ---- build stage: the workspace's release profile ----------------------------------------------
# The toolchain the project is built and tested with (rust-version in Cargo.toml is the floor).
FROM rust:1.95-slim-bookworm AS builder
WORKDIR /src
# git: worker/build.rs records the revision in every result's provenance (hence .git is in the
# build context). SQLite is compiled in (bundled) by the image's C toolchain.
RUN apt-get update \
    && apt-get install -y --no-install-recommends git \
    && rm -rf /var/lib/apt/lists/*
COPY . .
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --locked --release -p coordinator -p worker \
    && install -D -m 0755 target/release/coordinator /out/coordinator \
    && install -D -m 0755 target/release/worker /out/worker

# ---- runtime stage: Debian slim, no compiler, non-root ---------------------------------------
FROM debian:bookworm-slim AS runtime
# curl only for the health check of /healthz; tini reaps and forwards SIGTERM to the binary so
# the worker can drain.
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl tini \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 pulsefarm \
    && useradd --system --uid 10001 --gid pulsefarm --home-dir /var/lib/pulsefarm --shell /usr/sbin/nologin pulsefarm \
    && install -d -o pulsefarm -g pulsefarm -m 0750 /var/lib/pulsefarm /var/spool/pulsefarm
COPY --from=builder /out/coordinator /out/worker /usr/local/bin/
USER pulsefarm:pulsefarm
WORKDIR /var/spool/pulsefarm
# The database (and its token, <db>.token) live here: mount a volume on a local disk.
VOLUME ["/var/lib/pulsefarm"]
EXPOSE 8080
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/bin/tini", "--"]
CMD ["coordinator", "serve", "--db", "/var/lib/pulsefarm/farm.sqlite", "--listen", "0.0.0.0:8080"]
