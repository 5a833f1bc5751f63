# omniwarp serve: multi-stage build on Debian, runtime with Mesa's software Vulkan driver
# (lavapipe), so the GPU backend also works on nodes without a GPU (`--backend auto` then
# takes the native CPU path, which is faster than lavapipe; pass `--backend gpu` on GPU nodes
# with the vendor's Vulkan driver installed instead).
#
#   docker build -f deploy/Dockerfile -t omniwarp:latest .
#   docker run --rm -p 8080:8080 -v "$PWD/cameras:/data/cameras" omniwarp:latest
#
# Not built on the machine this file was written on (no Docker there).

FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p omniwarp-cli --bin omniwarp \
 && install -Dm755 target/release/omniwarp /out/omniwarp

FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      mesa-vulkan-drivers libvulkan1 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /nonexistent omniwarp \
 && mkdir -p /data/cameras /run/omniwarp \
 && chown omniwarp /data/cameras /run/omniwarp && chmod 700 /run/omniwarp
COPY --from=build /out/omniwarp /usr/local/bin/omniwarp
# Mesa wants a private runtime directory.
ENV XDG_RUNTIME_DIR=/run/omniwarp
USER omniwarp
# The calibration directory is the service's only state: mount a shared volume here.
VOLUME ["/data/cameras"]
EXPOSE 8080
ENTRYPOINT ["/usr/local/bin/omniwarp", "serve"]
CMD ["--addr", "0.0.0.0:8080", "--calib-dir", "/data/cameras"]
