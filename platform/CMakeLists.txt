ishot_library(platform
  SOURCES clock.cpp log.cpp signals.cpp statistics.cpp thread.cpp worker_pool.cpp
  DEPS Threads::Threads Boost::headers)
