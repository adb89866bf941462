# pyxy C kernel: host libraries, C tests, Cortex-M0 cross build, fuzzing.
#
#   make            build/libpyxy.so (for pyxy.native) and build/libpyxy.a
#   make test       table-driven C tests (tests/test_pyxy.c), also under ASan/UBSan when clang is there
#   make cross      arm-none-eabi-gcc -mcpu=cortex-m0 -Os: code size per object, RAM per frame width
#   make fuzz       libFuzzer target (clang); make fuzz-run FUZZ_SECONDS=20 runs it for that long
#                   (rows in chunks of 24 pixels, checked against a flood fill that classifies pixel by pixel)
#   make clean
#
# The host libraries are built for frames up to HOST_MAX_WIDTH pixels wide
# (pyxy's Python backend hands them frames of any size up to that); the
# cross build uses the defaults of include/pyxy_config.h (Pixy's 320).

CC ?= cc
CLANG ?= clang
CROSS_CC ?= arm-none-eabi-gcc
CROSS_SIZE ?= arm-none-eabi-size
BUILD ?= build
HOST_MAX_WIDTH ?= 8192
FUZZ_SECONDS ?= 20

WARNINGS = -std=c99 -Wall -Wextra -pedantic -Werror -Wshadow -Wconversion -Wno-sign-conversion
CFLAGS ?= -O2
# The host libraries: -O3 (gcc vectorises the classification loops only from -O3), this machine's
# vector instructions (numba's kernels use them too; HOST_ARCH= gives a library for any machine of this
# architecture) and rows classified HOST_CHUNK pixels at a time (PYXY_ROW_CHUNK, see pyxy_config.h).
HOST_OPT ?= -O3
HOST_ARCH ?= -march=native
HOST_CHUNK ?= 512
HOST_CFLAGS = $(WARNINGS) $(CFLAGS) $(HOST_OPT) $(HOST_ARCH) -fPIC -Iinclude -DPYXY_MAX_WIDTH=$(HOST_MAX_WIDTH) \
	-DPYXY_ROW_CHUNK=$(HOST_CHUNK)
CROSS_CFLAGS = $(WARNINGS) -mcpu=cortex-m0 -mthumb -Os -ffreestanding -ffunction-sections -fdata-sections -Iinclude

SOURCES = src/pyxy_color.c src/pyxy_blobs.c src/pyxy_select.c src/pyxy_wire.c
HEADERS = include/pyxy.h include/pyxy_config.h src/pyxy_internal.h
OBJECTS = $(SOURCES:src/%.c=$(BUILD)/obj/%.o)
CROSS_OBJECTS = $(SOURCES:src/%.c=$(BUILD)/arm/%.o)
TEST_HEADERS = tests/vectors.h tests/pyxy_signatures.h

.PHONY: all test cross fuzz fuzz-run clean

all: $(BUILD)/libpyxy.so $(BUILD)/libpyxy.a

$(BUILD)/obj/%.o: src/%.c $(HEADERS) Makefile
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/libpyxy.so: $(OBJECTS)
	$(CC) -shared -o $@ $(OBJECTS)

$(BUILD)/libpyxy.a: $(OBJECTS)
	rm -f $@
	ar rcs $@ $(OBJECTS)

# The tests run three builds of the kernel: the default (Pixy-sized) limits, one pixel at a time; small
# limits without moments, classified in chunks of 16 pixels (frames that exceed the limits must give
# PYXY_E_WIDTH / PYXY_E_RUNS, the others the same blobs); and, when clang is there, the default limits
# with the host library's chunks under AddressSanitizer and UndefinedBehaviorSanitizer.
SMALL_LIMITS = -DPYXY_MAX_WIDTH=64 -DPYXY_MAX_RUNS=8 -DPYXY_MOMENTS=0 -DPYXY_ROW_CHUNK=16
TEST_INPUTS = tests/test_pyxy.c $(SOURCES) $(HEADERS) $(TEST_HEADERS)
TEST_BUILD = -Iinclude -Isrc -Itests tests/test_pyxy.c $(SOURCES)

$(BUILD)/test_pyxy: $(TEST_INPUTS)
	@mkdir -p $(dir $@)
	$(CC) $(WARNINGS) $(CFLAGS) $(TEST_BUILD) -o $@

$(BUILD)/test_pyxy_small: $(TEST_INPUTS)
	@mkdir -p $(dir $@)
	$(CC) $(WARNINGS) $(CFLAGS) $(SMALL_LIMITS) $(TEST_BUILD) -o $@

$(BUILD)/test_pyxy_sanitized: $(TEST_INPUTS)
	@mkdir -p $(dir $@)
	$(CLANG) $(WARNINGS) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -DPYXY_ROW_CHUNK=$(HOST_CHUNK) \
		-DCOLOUR_STEP=7 $(TEST_BUILD) -o $@

test: $(BUILD)/test_pyxy $(BUILD)/test_pyxy_small
	$(BUILD)/test_pyxy
	$(BUILD)/test_pyxy_small
	@if command -v $(CLANG) >/dev/null 2>&1; then \
		$(MAKE) --no-print-directory $(BUILD)/test_pyxy_sanitized && $(BUILD)/test_pyxy_sanitized; \
	else echo "($(CLANG) not found: skipping the ASan/UBSan run)"; fi

$(BUILD)/arm/%.o: src/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CROSS_CC) $(CROSS_CFLAGS) -c $< -o $@

# Code size per object, then sizeof(pyxy_state) (the RAM a frame needs) per configuration.
cross: $(CROSS_OBJECTS)
	$(CROSS_SIZE) -t $(CROSS_OBJECTS)
	@sh tools/ram_table.sh "$(CROSS_CC)" "$(CROSS_SIZE)" "$(CROSS_CFLAGS)" $(BUILD)/arm

$(BUILD)/fuzz_pyxy: fuzz/fuzz_pyxy.c $(SOURCES) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CLANG) $(WARNINGS) -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
		-DPYXY_MAX_WIDTH=64 -DPYXY_ROW_CHUNK=24 -Iinclude -Isrc fuzz/fuzz_pyxy.c $(SOURCES) -o $@

fuzz: $(BUILD)/fuzz_pyxy

# libFuzzer's progress goes to build/fuzz.log; its end is shown (all of it on a failure, with the crashing input in build/).
fuzz-run: $(BUILD)/fuzz_pyxy
	@mkdir -p $(BUILD)/corpus
	@echo "fuzzing for $(FUZZ_SECONDS) s (log: $(BUILD)/fuzz.log)"
	@if $(BUILD)/fuzz_pyxy -max_total_time=$(FUZZ_SECONDS) -seed=1 -print_final_stats=1 -artifact_prefix=$(BUILD)/ \
		$(BUILD)/corpus fuzz/seeds > $(BUILD)/fuzz.log 2>&1; then tail -n 7 $(BUILD)/fuzz.log; \
	else tail -n 60 $(BUILD)/fuzz.log; exit 1; fi

clean:
	rm -rf $(BUILD)
