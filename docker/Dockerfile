# freefloat container image (docs/deployment.md).
#
#   docker build -f docker/Dockerfile -t freefloat:latest .
#   # offline (no registry): a local bookworm base from Debian's packages
#   bash docker/build-base-image.sh
#   docker build -f docker/Dockerfile --build-arg BASE_IMAGE=freefloat/bookworm-base:latest \
#     -t freefloat:latest .
#
# Two stages: `build` has the toolchain and the -dev packages (installed by
# scripts/install-deps.sh, the same list a developer machine uses) and builds
# only the `freefloat` binary; the runtime stage has the binary, the shared
# libraries it needs and nothing else, and runs as an unprivileged user.
# Every stage needs a Debian mirror through apt (the base image's sources).
ARG BASE_IMAGE=debian:bookworm-slim

FROM ${BASE_IMAGE} AS build
ARG BUILD_JOBS=2
ENV DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . /src
# Portable x86-64-v2 code (the default, not -march=native): the image runs on
# hosts other than the one that built it. Tests are built and run in CI, not here.
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DFREEFLOAT_BUILD_TESTS=OFF \
 && cmake --build /build --target freefloat -j"${BUILD_JOBS}" \
 && strip /build/app/freefloat \
 && /build/app/freefloat --version

FROM ${BASE_IMAGE} AS runtime
ENV DEBIAN_FRONTEND=noninteractive
# Runtime libraries: the DT_NEEDED entries of the binary (ldd), by Debian
# package (glog, cholmod, cxsparse: Ceres, linked statically, in the bridge). scripts/check-runtime-rootfs.sh reads this list (between the
# markers) and checks it in a bare debootstrap tree; the ldd check below
# fails the build when a library is missing.
# runtime-packages-begin
RUN apt-get update && apt-get install -y --no-install-recommends \
      libcholmod3 \
      libcxsparse3 \
      libgoogle-glog0v6 \
      libode8 \
      libopenblas0-pthread \
      libprotobuf32 \
      libyaml-cpp0.7 \
      libzmq5 \
      libstdc++6 \
 && rm -rf /var/lib/apt/lists/*
# runtime-packages-end
COPY --from=build /build/app/freefloat /usr/local/bin/freefloat
COPY docker/entrypoint.sh /usr/local/bin/freefloat-entrypoint
# Example training configs and the testbed's robot files (robot-sim --model).
COPY configs /opt/freefloat/configs
RUN if ldd /usr/local/bin/freefloat | grep 'not found'; then \
      echo 'runtime stage: a shared library of freefloat is missing (add its package above)' >&2; exit 1; fi \
 && freefloat --version \
 && groupadd --system --gid 10001 freefloat \
 && useradd --system --uid 10001 --gid 10001 --home-dir /home/freefloat --create-home \
      --shell /usr/sbin/nologin freefloat \
 && mkdir -p /runs /config /keys \
 && chown freefloat:freefloat /runs /keys
# Named volumes mounted at /runs and /keys start with these directories'
# owner, so the unprivileged learner can write its run directory there and
# the keygen service the fleet's keys.
VOLUME ["/runs"]
USER freefloat:freefloat
WORKDIR /home/freefloat
# Learner ports: ingest 5555, broadcast 5556, requests 5557; metrics 9100.
EXPOSE 5555 5556 5557 9100
ENTRYPOINT ["/usr/local/bin/freefloat-entrypoint"]
CMD ["freefloat", "--help"]
