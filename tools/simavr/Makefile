# cc_simavr: simavr harness for the cranecat firmware images (see README.md).
#   make -C tools/simavr            -> build/simavr/cc_simavr (command line)
#                                      build/simavr/libcc_simavr.so (the emulator's back end)
# The device models are the project's one copy (firmware/lib/emu_i2c, emu_esc), compiled in.
# Needs Debian's simavr, libsimavr-dev and libelf-dev (tools/apt-packages.txt).
ROOT    := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
OUT     ?= $(ROOT)/build/simavr
CXX     ?= c++
CXXFLAGS ?= -O2 -g
FWLIB   := $(ROOT)/firmware/lib
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
CXXFLAGS += -std=gnu++14 -Wall -Wextra -Werror $(SIMAVR_CFLAGS) \
            $(patsubst %,-I%,$(wildcard $(FWLIB)/*)) -I$(ROOT)/firmware/hostsim
LDLIBS  += $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf -lpthread

MODELS  := $(wildcard $(FWLIB)/emu_i2c/*.cpp) $(wildcard $(FWLIB)/emu_esc/*.cpp)
HEADERS := $(wildcard $(FWLIB)/*/*.h) $(wildcard $(ROOT)/firmware/hostsim/*.h)
SRC     := $(ROOT)/tools/simavr/cc_simavr.cpp
# the library leaves the command line's report functions unused
LIBSRC  := $(ROOT)/tools/simavr/cc_simavr_lib.cpp $(FWLIB)/app_input/zero_store.cpp

all: $(OUT)/cc_simavr $(OUT)/libcc_simavr.so

$(OUT)/cc_simavr: $(SRC) $(MODELS) $(HEADERS) $(ROOT)/tools/simavr/Makefile
	@mkdir -p $(OUT)
	$(CXX) $(CXXFLAGS) -o $@.part $(SRC) $(MODELS) $(LDLIBS) && mv $@.part $@

$(OUT)/libcc_simavr.so: $(SRC) $(LIBSRC) $(MODELS) $(HEADERS) $(ROOT)/tools/simavr/Makefile
	@mkdir -p $(OUT)
	$(CXX) $(CXXFLAGS) -Wno-unused-function -fPIC -shared -fvisibility=hidden -o $@.part $(LIBSRC) $(MODELS) $(LDLIBS) \
	  && mv $@.part $@

clean:
	rm -f $(OUT)/cc_simavr $(OUT)/libcc_simavr.so

.PHONY: all clean
