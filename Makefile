# The two commands of the README. Everything else is reachable through tools/hdrac.
.PHONY: all build demo test bench soak results clean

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

bench: build
	@tools/hdrac bench -o out/bench.json

results: build
	@scripts/results.sh

clean:
	rm -rf build out
