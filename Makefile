# finger_synth: set-up, tests and the main commands. See README.md.

.PHONY: setup test test-oldest demo lint lock clean

setup:
	scripts/setup_env.sh

# TEST_ARGS: extra pytest arguments (e.g. TEST_ARGS='test/test_lint.py -x').
test:
	scripts/run_tests.sh $(TEST_ARGS)

# The ROS-free tests against the oldest supported numpy, scipy, scikit-learn and the lower
# bounds of requirements/runtime.txt, in .venv-oldest (README, Supported versions). A target of
# its own, not part of `make test` (it would nearly double it for a check whose outcome changes
# only when the code or the requirements do); CI runs it after `make test`.
test-oldest:
	scripts/test_oldest.sh $(TEST_ARGS)

# DEMO_ARGS: extra demo arguments (e.g. DEMO_ARGS=--quick).
demo: setup
	OPENBLAS_NUM_THREADS=1 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( ($$$$ % 51) + 51 ))} .venv/bin/python -m finger_synth demo --out out/demo $(DEMO_ARGS)

lint:
	scripts/run_tests.sh -m linter

lock: setup
	.venv/bin/pip freeze | grep -viE '^(tf2[-_]msgs|finger[-_]synth)' > requirements/constraints.txt

clean:
	rm -rf .venv .venv-oldest .cache build install log out
