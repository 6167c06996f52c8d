# syntax=docker/dockerfile:1
# The evdevs image for cluster sweeps (deploy/README.md): the release binary and the bundled
# models (so the studies in models/studies/ run as they are). Build from the repository root:
#   docker build -f deploy/Dockerfile -t evdevs:0.1.0 .
# deploy/Dockerfile.dockerignore keeps target/ and .git/ out of the build context.

FROM rust:1-slim-bookworm AS build
WORKDIR /src
# Cargo reads every target of the manifest (tests, examples), so the whole tree is copied.
COPY . .
# --locked: exactly the dependency versions of Cargo.lock. Debug info is dropped (symbols kept).
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    CARGO_PROFILE_RELEASE_DEBUG=0 cargo build --release --locked --bin evdevs \
    && cp target/release/evdevs /usr/local/bin/evdevs

FROM debian:bookworm-slim
# An unprivileged user; uid/gid 1000 match deploy/k8s (runAsUser, fsGroup).
RUN groupadd --gid 1000 evdevs && useradd --uid 1000 --gid 1000 --create-home evdevs
COPY --from=build /usr/local/bin/evdevs /usr/local/bin/evdevs
COPY models /opt/evdevs/models
USER 1000:1000
WORKDIR /home/evdevs
ENTRYPOINT ["evdevs"]
CMD ["--help"]
