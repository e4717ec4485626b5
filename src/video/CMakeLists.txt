splatcast_add_module(NAME video
  SOURCES mp4_writer.cpp opus_file.cpp
  PUBLIC_DEPS splatcast::core
  PRIVATE_DEPS PkgConfig::FFMPEG PkgConfig::AVFORMAT)
