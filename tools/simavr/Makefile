# cc_simavr: simavr harness for the cranecat firmware images (see README.md).
#   make -C tools/simavr            -> build/simavr/cc_simavr
# The device models are the project's one copy (firmware/lib/emu_i2c, emu_esc), compiled in.
# Needs Debian's libsimavr-dev and libelf-dev (tools/apt-packages.txt).
ROOT    := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
OUT     ?= $(ROOT)/build/simavr
CXX     ?= c++
CXXFLAGS ?= -O2 -g
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
CXXFLAGS += -std=gnu++14 -Wall -Wextra -Werror $(SIMAVR_CFLAGS) \
            -I$(ROOT)/firmware/lib/emu_i2c -I$(ROOT)/firmware/lib/emu_esc -I$(ROOT)/firmware/lib/hal
LDLIBS  += $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf

MODELS  := $(wildcard $(ROOT)/firmware/lib/emu_i2c/*.cpp) $(wildcard $(ROOT)/firmware/lib/emu_esc/*.cpp)
HEADERS := $(wildcard $(ROOT)/firmware/lib/emu_i2c/*.h) $(wildcard $(ROOT)/firmware/lib/emu_esc/*.h) \
           $(wildcard $(ROOT)/firmware/lib/hal/*.h)
SRC     := $(ROOT)/tools/simavr/cc_simavr.cpp

$(OUT)/cc_simavr: $(SRC) $(MODELS) $(HEADERS) $(ROOT)/tools/simavr/Makefile
	@mkdir -p $(OUT)
	$(CXX) $(CXXFLAGS) -o $@ $(SRC) $(MODELS) $(LDLIBS)

clean:
	rm -f $(OUT)/cc_simavr

.PHONY: clean
