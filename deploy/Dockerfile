# smnet-server, headless, as a non-root user. Build from the repository root:
#   docker build -f deploy/Dockerfile -t smnet .
# Stage 1 builds with the project's own install script; stage 2 holds only runtime libraries, the two
# binaries, configs/ and models/.
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN bash scripts/install-deps.sh \
 && cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSMNET_BUILD_TESTS=OFF -DSMNET_BUILD_BENCH=OFF \
 && cmake --build /build --target smnet-server smnet \
 && deploy/runtime_packages.sh /build/bin/smnet-server /build/bin/smnet > /build/runtime-packages.txt

# The runtime packages are derived from the binaries' linked libraries (deploy/runtime_packages.sh); the
# container test (tests/deploy/container_test.sh) builds this stage's root file system the same way.
FROM debian:12-slim AS runtime
COPY --from=build /build/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $(cat /tmp/runtime-packages.txt) \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --home-dir /var/lib/smnet --shell /usr/sbin/nologin smnet \
 && mkdir -p /var/lib/smnet && chown smnet:smnet /var/lib/smnet
COPY --from=build /build/bin/smnet-server /build/bin/smnet /usr/local/bin/
COPY configs/ /opt/smnet/configs/
COPY models/ /opt/smnet/models/
# The viewer the HTTP endpoint serves (with SMNET_HTTP_PORT): its page and the three.js modules it loads.
COPY viewer/index.html viewer/viewer.js /opt/smnet/viewer/
COPY --from=build /src/viewer/node_modules/three/build/three.module.js /src/viewer/node_modules/three/build/three.core.js \
     /opt/smnet/viewer/node_modules/three/build/
COPY --from=build /src/viewer/node_modules/three/examples/jsm/controls/OrbitControls.js \
     /opt/smnet/viewer/node_modules/three/examples/jsm/controls/
COPY deploy/entrypoint.sh deploy/healthcheck.sh deploy/dds_config.sh deploy/dds_security.sh /usr/local/bin/
WORKDIR /opt/smnet
USER smnet
VOLUME /var/lib/smnet
ENV SMNET_CONFIG=/opt/smnet/configs/server.yaml \
    SMNET_DATA_DIR=/var/lib/smnet \
    SMNET_DOMAIN=0 \
    SMNET_DDS_INTERFACE=eth0 \
    SMNET_DDS_PEERS= \
    SMNET_HTTP_PORT=0 \
    SMNET_HTTP_ADDRESS=0.0.0.0
# DDS discovery and data use UDP 7400 + 250 * domain + ... (see deploy/README.md); with SMNET_HTTP_PORT set,
# /metrics and /health on that TCP port, reachable only where it is published.
HEALTHCHECK --interval=30s --timeout=20s --start-period=60s --retries=3 CMD ["/usr/local/bin/healthcheck.sh"]
ENTRYPOINT ["/usr/local/bin/entrypoint.sh"]
