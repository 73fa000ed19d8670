# The two commands of the README. Everything else is reachable through tools/hdrac.
.PHONY: all build demo test bench soak results sweep fuzz clean

all: build

build:
	@scripts/bootstrap.sh

demo: build
	@scripts/demo.sh

test: build
	@scripts/test.sh

# Log integrity over 10 minutes at 1 kHz in real time while every core stalls 20 ms a second, hdrac-logger
# beside lcm-logger (SOAK_SECONDS=N for a shorter run; make test runs 60 s of it, faults.logger_stall).
soak: build
	@scripts/soak.sh

# Coverage-guided fuzzing (tests/fuzz/, clang-14 with libFuzzer, AddressSanitizer and UBSan, in build-fuzz/):
# each harness's corpus and regression inputs once, then FUZZ_SECONDS of fuzzing each (default 300); prints
# per harness the executions, the coverage (edges) and the findings. `make test` runs it for 20 s each.
FUZZ_SECONDS ?= 300
fuzz: build
	@FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/fuzz.sh

# The timed sections (out/bench.json), then the tick's instruction count under callgrind (out/bench-instructions.json).
bench: build
	@tools/hdrac bench -o out/bench.json
	@tools/hdrac bench --only instructions -o out/bench-instructions.json

# The any-arm sweep (docs/sweep.md): example-robot-data's arms and robot/*.urdf, through the daemons in
# lockstep, two runs at a time, inside a private network namespace. SWEEP_ARGS is passed on, e.g.
# make sweep SWEEP_ARGS="--arms ur10,z1 --starts 5".
SWEEP_ARGS ?= --starts 3
sweep: build
	@scripts/bootstrap.sh --sweep-venv
	@tests/netns-run tools/hdrac sweep $(SWEEP_ARGS)

results: build
	@scripts/results.sh

clean:
	rm -rf build build-fuzz out
