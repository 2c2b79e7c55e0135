# The crane binary and the shipped experiments, for the Kubernetes Jobs (docs/cluster.md).
# Built from the repository's root, which is the build context:
#
#   docker build -f tools/cluster/Dockerfile -t crane:0.1.0 .
#
# (Dockerfile.dockerignore beside this file keeps target/ and .git out of the context.)

FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
# --locked: the Cargo.lock the repository's tests ran with.
RUN cargo build --release --locked -p crane-cli \
    && install -D -m 0755 target/release/crane /out/crane

FROM debian:bookworm-slim
# crane links only the C library, libm and libgcc_s, which the slim image has.
COPY --from=build /out/crane /usr/local/bin/crane
COPY experiments /opt/crane/experiments
# The uid the manifests run as (runAsUser, fsGroup); /data is where they mount the claim.
RUN useradd --uid 1000 --create-home crane && mkdir -p /data && chown crane:crane /data
USER 1000
WORKDIR /data
# No ENTRYPOINT: the Jobs give the command (`crane sweep ...`), `docker run IMAGE crane --help` works.
CMD ["crane", "--help"]
