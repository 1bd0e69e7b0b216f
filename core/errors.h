// facerig error types. Libraries throw these; the CLI turns them into exit codes
// (InvalidInput/IoError/SolverError -> exit 1 with one line on stderr).
#pragma once

#include <stdexcept>
#include <string>

namespace facerig {

/// Base of every facerig error. what() says what was wrong, where, and what to do.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The input (a file's content, a parameter, geometry) is invalid.
class InvalidInput : public Error {
 public:
  using Error::Error;
};

/// A file could not be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A numerical solver failed (singular system, no convergence).
class SolverError : public Error {
 public:
  using Error::Error;
};

/// "<what>, <file>:<line>" helper used by the readers.
std::string Where(const std::string& file, long line = -1);

}  // namespace facerig
