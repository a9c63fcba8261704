# A thin wrapper over CMake for the two commands of the README's quick start:
#   make run    installs what is missing, builds, and starts orientd on its defaults, with the
#               3D viewer at http://127.0.0.1:47801/
#   make test   installs what is missing, builds the normal and the sanitizer configuration,
#               and runs every test of both under ctest
#   make install    builds and installs into PREFIX (default /usr/local; DESTDIR is honoured):
#                   orientd, orientctl, liborient, its headers and liborient.pc, the Python
#                   package, the man pages, the systemd unit and (if absent) the settings file
#   make uninstall  removes every file the last install wrote (build/install_manifest.txt)
#   make deb        a Release build for /usr packaged as build-deb/orientd_VERSION_ARCH.deb
JOBS      ?= 2
BUILD     ?= build
ASAN      ?= build-asan
CTEST_ARGS ?= --output-on-failure -j$(JOBS)
PREFIX    ?= /usr/local

.PHONY: all deps build build-asan run test test-release test-asan bench format lint fuzz clean \
	install uninstall deb

all: build

deps:
	@scripts/install-deps.sh

build: deps
	cmake -S . -B $(BUILD) -DORIENT_WERROR=ON
	cmake --build $(BUILD) -j$(JOBS)

build-asan: deps
	cmake -S . -B $(ASAN) -DORIENT_WERROR=ON -DORIENT_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug
	cmake --build $(ASAN) -j$(JOBS)

run: build
	./$(BUILD)/daemon/orientd --http-port 47801 --http-root web

test-release: build
	ctest --test-dir $(BUILD) $(CTEST_ARGS)

test-asan: build-asan
	ctest --test-dir $(ASAN) $(CTEST_ARGS)

test: test-release test-asan

bench: deps
	@scripts/install-deps.sh valgrind
	@scripts/install-deps.sh redis-server || echo "bench: redis-server could not be installed: measure 13 says so"
	cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release
	cmake --build build-bench -j$(JOBS)
	bench/run build-bench

# The parser's libFuzzer target, for FUZZ_SECONDS (default 600); see tests/fuzz/README.md.
FUZZ_SECONDS ?= 600
fuzz:
	@scripts/install-deps.sh clang libclang-rt-14-dev
	CC=clang cmake -S . -B build-fuzz -DORIENT_FUZZ=ON
	cmake --build build-fuzz -j$(JOBS) --target fuzz_msg_request fuzz_msg_reply
	mkdir -p build-fuzz/corpus
	nice build-fuzz/tests/fuzz/fuzz_msg_request -max_total_time=$(FUZZ_SECONDS) -jobs=1 \
	  -dict=tests/fuzz/msg.dict -max_len=4200 build-fuzz/corpus tests/fuzz/corpus

install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

deb: deps
	cmake -S . -B build-deb -DORIENT_WERROR=ON -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_INSTALL_PREFIX=/usr -DBUILD_TESTING=OFF
	cmake --build build-deb -j$(JOBS)
	cd build-deb && cpack -G DEB
	@ls build-deb/*.deb

uninstall:
	@test -f $(BUILD)/install_manifest.txt || { echo "nothing installed from $(BUILD)"; exit 1; }
	xargs -d '\n' rm -fv -- < $(BUILD)/install_manifest.txt

format:
	clang-format -i $$(git ls-files '*.c' '*.h')

lint: build
	cppcheck --quiet --error-exitcode=1 --enable=warning,performance,portability \
	  --inline-suppr -I proto -I daemon -I lib -I lib/include -I client proto daemon lib client
	clang-tidy -p $(BUILD) --quiet $$(git ls-files 'proto/*.c' 'daemon/*.c' 'lib/*.c' 'client/*.c')

clean:
	rm -rf $(BUILD) $(ASAN) build-fuzz build-deb
