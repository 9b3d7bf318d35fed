# Builds the C and C++ tests, the C/C++ examples and the C++ bench against the built C
# library. tests/cpp/run.sh drives it; by hand:
#   make -C tests/cpp FBRMS_LIB_DIR=$PWD/target/release
HERE := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
ROOT := $(abspath $(HERE)/../..)
FBRMS_LIB_DIR ?= $(ROOT)/target/release
BUILD ?= $(HERE)/build
EIGEN_CFLAGS ?= $(shell pkg-config --cflags eigen3 2>/dev/null || echo -I/usr/include/eigen3)

CC ?= cc
CXX ?= c++
C99FLAGS := -std=c99 -Wall -Wextra -Werror -pedantic -O2 -g
# GCC 12 reports a false maybe-uninitialized inside Eigen's triangular products.
CXXFLAGS := -std=c++17 -Wall -Wextra -Wno-maybe-uninitialized -O2 -g
INCLUDES := -I$(ROOT)/include
# Programs record the library's SONAME, libfbrms.so.N, which cargo does not write: the
# loader finds it as a link in $(RUNTIME) to the built libfbrms.so.
SONAME := $(shell readelf -d $(FBRMS_LIB_DIR)/libfbrms.so 2>/dev/null | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p')
RUNTIME := $(BUILD)/lib
LINK := -L$(FBRMS_LIB_DIR) -Wl,-rpath,$(RUNTIME) -lfbrms -lm -pthread

PROGRAMS := $(BUILD)/test_capi $(BUILD)/test_spatial $(BUILD)/test_c $(BUILD)/example_c $(BUILD)/example_cpp $(BUILD)/example_spatial_deck $(BUILD)/bench_capi $(BUILD)/fmu_dlopen

all: $(PROGRAMS) $(RUNTIME)/$(SONAME)

$(BUILD):
	mkdir -p $@

$(RUNTIME)/$(SONAME): $(FBRMS_LIB_DIR)/libfbrms.so
	@test -n "$(SONAME)" || { echo "$< has no SONAME"; exit 1; }
	mkdir -p $(RUNTIME) && ln -sf $< $@

$(BUILD)/test_capi: $(HERE)/test_capi.cpp $(HERE)/check.hpp $(ROOT)/include/fbrms.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INCLUDES) $(EIGEN_CFLAGS) $< -o $@ $(LINK)

$(BUILD)/test_spatial: $(HERE)/test_spatial.cpp $(HERE)/check.hpp $(ROOT)/include/fbrms.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INCLUDES) $(EIGEN_CFLAGS) $< -o $@ $(LINK)

$(BUILD)/test_c: $(ROOT)/tests/c/test_capi.c $(ROOT)/include/fbrms.h | $(BUILD)
	$(CC) $(C99FLAGS) $(INCLUDES) $< -o $@ $(LINK)

$(BUILD)/example_c: $(ROOT)/examples/c/scenario.c $(ROOT)/include/fbrms.h | $(BUILD)
	$(CC) $(C99FLAGS) $(INCLUDES) $< -o $@ $(LINK)

$(BUILD)/example_cpp: $(ROOT)/examples/cpp/scenario.cpp $(ROOT)/include/fbrms.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INCLUDES) $(EIGEN_CFLAGS) $< -o $@ $(LINK)

$(BUILD)/example_spatial_deck: $(ROOT)/examples/cpp/spatial_deck.cpp $(ROOT)/include/fbrms.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INCLUDES) $(EIGEN_CFLAGS) $< -o $@ $(LINK)

$(BUILD)/bench_capi: $(HERE)/bench_capi.cpp $(ROOT)/include/fbrms.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INCLUDES) $< -o $@ $(LINK)

# Loads an FMU's binary at run time: links neither libfbrms nor anything FMI.
$(BUILD)/fmu_dlopen: $(ROOT)/examples/c/fmu_dlopen.c | $(BUILD)
	$(CC) $(C99FLAGS) -D_POSIX_C_SOURCE=200809L $< -o $@ -ldl -lm

clean:
	rm -rf $(BUILD)

.PHONY: all clean
