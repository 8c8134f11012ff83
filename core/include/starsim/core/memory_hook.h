#pragma once
// A function run once, before the first memory check of the process
// (limits.h: memory_limit_bytes, memory_excess, check_memory). The CLI sets it
// to load the image plugin whose libraries count against RLIMIT_AS, so the
// checks see them, while input refused before any check never pays for the
// load (a bad scenario is rejected in milliseconds).
namespace starsim {

void set_before_memory_check(void (*hook)());

}  // namespace starsim
