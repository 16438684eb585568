# Sourced by the lane scripts: `until_epoch VALUE WHO` prints VALUE (any time `date -d`
# reads) as seconds since the epoch. A bare clock time already past today means the next
# day's (UNTIL=01:30 given at 22:45); any other time in the past, or no time at all, is a
# usage error naming the value (exit 2).
until_epoch() {
  local value=$1 who=$2 s
  s=$(date -d "$value" +%s 2> /dev/null) || { echo "$who: UNTIL=$value is not a time" >&2; exit 2; }
  if [ "$s" -le "$(date +%s)" ]; then
    if [[ $value =~ ^[0-9]{1,2}:[0-9]{2}(:[0-9]{2})?$ ]]; then
      s=$((s + 86400))
    else
      echo "$who: UNTIL=$value is in the past" >&2; exit 2
    fi
  fi
  echo "$s"
}
