# The two commands of the README: `make run` and `make test`.
# Both create the virtual environment on first use and install the project into it.
# Each step says what it does first: on a fresh machine the first one takes a while.
# `make firmware` builds the C firmware for the ATmega328P and its simavr host
# program (system packages: see .ci/run and docs/firmware-avr.md).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test test-firmware bench clean firmware

# The install byte-compiles every file (no --no-compile): with PYTHONDONTWRITEBYTECODE set,
# as on this project's machines, a module compiled at first import is never written back,
# and the suite's hundreds of process starts would compile their imports each time.
$(STAMP): pyproject.toml
	@echo "make: creating the virtual environment $(VENV) (first use, or pyproject.toml changed)"
	$(PYTHON) -m venv $(VENV)
	@echo "make: updating pip in $(VENV)"
	$(PY) -m pip install --quiet --upgrade pip
	@echo "make: installing djsm-robot and its test tools into $(VENV) (up to a minute on a fresh machine)"
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)
	@echo "make: $(VENV) is ready"

run: $(STAMP)
	@echo "make: djsm run: train by reinforcement, evaluate, print the knowledge base"
	$(VENV)/bin/djsm run

# Before the suite: the install runs pip on one core while the AVR build (8 s of CPU)
# takes the other, rather than a test worker's core later (without its toolchain it is
# left to the suite, which skips the AVR tests with one line; a build that fails is the
# AVR tests' failure there, with the compiler's output).  Then the project's own modules
# are compiled once: the editable install leaves them to each process, and with
# PYTHONDONTWRITEBYTECODE set (as on this project's machines) each of the suite's
# hundreds of processes would compile what it imports again.
test:
	@$(MAKE) -j2 --no-print-directory $(STAMP) test-firmware
	@$(PY) -m compileall -q -j0 protocol firmware_model sim host tests
	@echo "make: running the test suite, one worker per core (a few minutes)"
	$(PY) -m pytest -q -n auto --dist loadfile

# Named through a variable: a recipe line that names $(MAKE) itself is run even by
# `make -n`, and a dry run must write nothing.  The build takes the lock the suite's
# own build takes (host/runtime/avr.py), so the suite finds it made.
FIRMWARE_BUILD = env MAKEFLAGS= $(MAKE) -s --no-print-directory firmware

test-firmware:
	@if command -v avr-gcc >/dev/null && pkg-config --exists simavr 2>/dev/null; then \
	    echo "make: building the AVR firmware for its tests (log: $(AVR_OUT)/build.log)"; \
	    mkdir -p $(AVR_OUT); \
	    flock build/.make-firmware.lock $(FIRMWARE_BUILD) >$(AVR_OUT)/build.log 2>&1 || true; \
	fi

bench: $(STAMP)
	@echo "make: djsm bench: measuring the speed figures, then rewriting docs/bench.json and the README block"
	$(VENV)/bin/djsm bench --json docs/bench.json --readme README.md

# --- the real firmware ------------------------------------------------------------
AVR_SRC_DIR := firmware_model/avr
AVR_OUT     := build/avr
AVR_MCU     := atmega328p
AVR_F_CPU   := 16000000UL
AVR_SRCS    := $(addprefix $(AVR_SRC_DIR)/,main.c board.c learner.c kb.c flash.c cfgimage.c frame.c uart.c)
AVR_HDRS    := $(wildcard $(AVR_SRC_DIR)/*.h)
AVR_CFLAGS  := -mmcu=$(AVR_MCU) -DF_CPU=$(AVR_F_CPU) -Os -std=c99 -Wall -Wextra -Werror \
               -ffunction-sections -fdata-sections -I/usr/include/simavr
# The .mmcu section tells simavr the part and clock; it is stripped from the HEX.
AVR_LDFLAGS := -Wl,--gc-sections -Wl,--undefined=_mmcu,--section-start=.mmcu=0x910000
SIMHOST_SRC := $(AVR_SRC_DIR)/simhost/djsm_simavr.c

firmware: $(AVR_OUT)/djsm.elf $(AVR_OUT)/djsm.hex $(AVR_OUT)/djsm-simavr $(AVR_OUT)/stack.json
	@$(AVR_SRC_DIR)/check_size.sh $(AVR_OUT)/djsm.elf $(AVR_OUT)/stack.json

$(AVR_OUT)/djsm.elf: $(AVR_SRCS) $(AVR_HDRS)
	@echo "make: compiling the AVR firmware for the $(AVR_MCU)"
	@mkdir -p $(AVR_OUT)
	avr-gcc $(AVR_CFLAGS) -o $@ $(AVR_SRCS) $(AVR_LDFLAGS)

$(AVR_OUT)/djsm.hex: $(AVR_OUT)/djsm.elf
	avr-objcopy -R .mmcu -R .eeprom -O ihex $< $@

$(AVR_OUT)/djsm-simavr: $(SIMHOST_SRC)
	@echo "make: compiling the simavr host program"
	@mkdir -p $(AVR_OUT)
	gcc -O2 -std=gnu99 -Wall -Wextra -Werror -o $@ $< $$(pkg-config --cflags --libs simavr) -lelf

# The deepest stack over a recorded workload that runs every handler (stack_workload.bin,
# made by python -m host.lab.avr_workload from host sessions with the model): measured, not estimated.
$(AVR_OUT)/stack.json: $(AVR_OUT)/djsm.elf $(AVR_OUT)/djsm-simavr $(AVR_SRC_DIR)/stack_workload.bin
	@echo "make: measuring the stack over the recorded workload in simavr"
	$(AVR_OUT)/djsm-simavr --replay $(AVR_SRC_DIR)/stack_workload.bin --flash $(AVR_OUT)/stack.flash \
	    --stats $@ $(AVR_OUT)/djsm.elf
	@rm -f $(AVR_OUT)/stack.flash

clean:
	rm -rf $(VENV) build *.egg-info
