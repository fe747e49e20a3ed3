# SPDX-License-Identifier: MIT
# sim/pysim.mk - the Python side of the simulation (package swipenav_sim):
# the paper's Figure 5 demo and the SIL speed benchmark.
#
#   make demo-fig5       (called by `make demo`) both Figure 5 runs through the
#                        SIL -> build/demo/fig5.png, build/demo/summary.json;
#                        fails when the paper's claims do not hold
#   make bench-sil-speed (in BENCH_TARGETS) simulated s per wall s of the SIL vs
#                        the float reference model on the gesture scenario
#                        -> build/bench/sil_speed.part.json
#
# The SIL binary's rule lives in sim/sil.mk (included after this file, so the
# path is spelled out here instead of using its variable).

PYSIM_SIL := $(BUILD)/sim/swipenav-sil
PYSIM_DEMO_DIR := $(BUILD)/demo

.PHONY: demo-fig5 bench-sil-speed

demo-fig5: $(PYSIM_SIL) | $(SETUP_VENV_STAMP)
	@$(VENV)/bin/swipenav-demo-fig5 --sil $(PYSIM_SIL) --out $(PYSIM_DEMO_DIR)

bench-sil-speed: $(PYSIM_SIL) | $(SETUP_VENV_STAMP)
	@mkdir -p $(BUILD)/bench
	@$(VENV)/bin/swipenav-bench-sil --sil $(PYSIM_SIL) --out $(BUILD)/bench/sil_speed.part.json

BENCH_TARGETS += bench-sil-speed
